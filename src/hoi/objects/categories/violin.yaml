name: violin
description: >
  Full-size (4/4) violin, 60 cm: 35.6 cm body (bouts 16.3 / 10.4 / 21.3 cm, 3.2 cm ribs
  with arched plates), neck, fingerboard, pegbox, scroll, bridge, tailpiece, four strings,
  end button and a chin rest on the -X side of the tailpiece.
canonical_frame: >
  Long axis +Y from the end button (-Y) to the scroll (+Y); the strings face +Z (front);
  "left" = +X (the chin rest sits at -X); origin at the bounding-box centre. Authoring
  frame: body centre at y = 0.
typical_size: 0.60
primitives:
  - &body
    type: extrusion               # ribs
    part: body
    depth: 0.032
    mirror_x: true
    smooth: 3
    outline:
      [[0.0000, 0.1778], [0.0336, 0.1741], [0.0576, 0.1629], [0.0730, 0.1451], [0.0806, 0.1217],
       [0.0816, 0.1030], [0.0778, 0.0842], [0.0696, 0.0702], [0.0586, 0.0585], [0.0552, 0.0421],
       [0.0542, 0.0187], [0.0557, -0.0047], [0.0624, -0.0234], [0.0768, -0.0374], [0.0936, -0.0515],
       [0.1032, -0.0749], [0.1066, -0.1030], [0.1018, -0.1310], [0.0888, -0.1544], [0.0648, -0.1708],
       [0.0336, -0.1769], [0.0000, -0.1778]]
  - <<: *body                     # arching of the top and back plates
    depth: 0.062
    scale: [0.9, 0.95, 1.0]
  - {type: box, part: neck, size: [0.025, 0.14, 0.028], center: [0, 0.245, 0.024], refine: 0.02}
  - {type: box, part: fingerboard, start: [0, 0.31, 0.038], end: [0, 0.04, 0.050],
     size: [0.03, 0.006], refine: 0.03}
  - {type: box, part: nut, size: [0.022, 0.004, 0.007], center: [0, 0.3065, 0.042]}
  - {type: box, part: pegbox, size: [0.022, 0.075, 0.026], center: [0, 0.345, 0.022]}
  - {type: cylinder, part: pegs, start: [-0.032, 0.33, 0.022], end: [0.032, 0.33, 0.022],
     radius: 0.004, segments: 8}
  - {type: cylinder, part: pegs, start: [-0.032, 0.36, 0.022], end: [0.032, 0.36, 0.022],
     radius: 0.004, segments: 8}
  - {type: torus, part: scroll, axis: [1, 0, 0], center: [0, 0.395, 0.022],
     major_radius: 0.011, minor_radius: 0.0065, segments: 16, tube_segments: 8}
  - {type: box, part: bridge, size: [0.042, 0.005, 0.032], center: [0, -0.02, 0.045]}
  - {type: box, part: tailpiece, start: [0, -0.045, 0.04], end: [0, -0.155, 0.032],
     size: [0.036, 0.005]}
  - {type: cylinder, part: strings, start: [0.0165, -0.02, 0.0605], end: [0.0075, 0.3065, 0.043],
     radius: 0.0006, segments: 6, length_segments: 8, mirror: x}
  - {type: cylinder, part: strings, start: [0.0055, -0.02, 0.0605], end: [0.0025, 0.3065, 0.043],
     radius: 0.0006, segments: 6, length_segments: 8, mirror: x}
  - {type: cylinder, part: end_button, start: [0, -0.172, 0], end: [0, -0.184, 0],
     radius: 0.005, segments: 10}
  - {type: sphere, part: chinrest, radius: 1.0, subdivisions: 2,
     scale: [0.035, 0.022, 0.012], center: [-0.045, -0.14, 0.036]}
keypoints:
  - name: scroll
    select: {parts: [scroll]}
  - name: nut
    select: {parts: [nut]}
  - name: neck_heel
    select: {parts: [neck], box: {min: [null, null, null], max: [null, 0.20, null]}}
  - name: body_top
    select: {parts: [body], box: {min: [-0.015, 0.171, null], max: [0.015, null, null]}}
  - name: upper_bout_left
    select: {parts: [body], box: {min: [0.07, 0.085, null], max: [null, 0.125, null]}}
  - name: upper_bout_right
    select: {parts: [body], box: {min: [null, 0.085, null], max: [-0.07, 0.125, null]}}
  - name: waist_left
    select: {parts: [body], box: {min: [0.04, 0.0, null], max: [null, 0.04, null]}}
  - name: waist_right
    select: {parts: [body], box: {min: [null, 0.0, null], max: [-0.04, 0.04, null]}}
  - name: lower_bout_left
    select: {parts: [body], box: {min: [0.09, -0.12, null], max: [null, -0.085, null]}}
  - name: lower_bout_right
    select: {parts: [body], box: {min: [null, -0.12, null], max: [-0.09, -0.085, null]}}
  - name: end_button
    select: {parts: [end_button], box: {min: [null, null, null], max: [null, -0.1835, null]}}
  - name: chinrest
    select: {parts: [chinrest]}
  - name: bridge
    select: {parts: [bridge], box: {min: [null, null, 0.058], max: [null, null, null]}}
  - name: fingerboard_end
    select: {parts: [fingerboard], box: {min: [null, null, null], max: [null, 0.05, null]}}
contact_regions:
  neck: {parts: [neck, fingerboard, nut], box: {min: [null, 0.175, null], max: [null, null, null]}}
  chin_rest: {parts: [chinrest]}
  shoulder: {parts: [body], box: {min: [null, null, null], max: [null, -0.05, -0.02]}}
  bow_region: {parts: [strings], box: {min: [null, -0.015, null], max: [null, 0.04, null]}}
symmetry:
  type: none
