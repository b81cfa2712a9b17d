name: cello
description: >
  Full-size (4/4) cello, 1.25 m with the endpin retracted: 76 cm body (bouts 34 / 22.6 /
  44.4 cm, 12 cm ribs with arched plates), neck, fingerboard, pegbox, scroll, bridge,
  tailpiece, four strings, endpin.
canonical_frame: >
  Long axis +Y from the endpin (-Y) to the scroll (+Y); the strings face +Z (front); "left"
  = +X; origin at the bounding-box centre. Authoring frame: body centre at y = 0.
typical_size: 1.25
primitives:
  - &body
    type: extrusion               # ribs: outline in XY, 12 cm deep along Z
    part: body
    depth: 0.12
    mirror_x: true
    smooth: 3
    outline: &cello_outline
      [[0.0, 0.38], [0.07, 0.372], [0.12, 0.348], [0.152, 0.31], [0.168, 0.26], [0.17, 0.22],
       [0.162, 0.18], [0.145, 0.15], [0.122, 0.125], [0.115, 0.09], [0.113, 0.04],
       [0.116, -0.01], [0.13, -0.05], [0.16, -0.08], [0.195, -0.11], [0.215, -0.16],
       [0.222, -0.22], [0.212, -0.28], [0.185, -0.33], [0.135, -0.365], [0.07, -0.378],
       [0.0, -0.38]]
  - <<: *body                     # arching of the top and back plates (inset, deeper)
    depth: 0.17
    scale: [0.9, 0.95, 1.0]
  - {type: box, part: neck, size: [0.045, 0.32, 0.065], center: [0, 0.51, 0.0625], refine: 0.03}
  - {type: box, part: fingerboard, start: [0, 0.67, 0.095], end: [0, 0.09, 0.125],
     size: [0.045, 0.012], refine: 0.04}
  - {type: box, part: nut, size: [0.03, 0.006, 0.012], center: [0, 0.664, 0.1]}
  - {type: box, part: pegbox, size: [0.04, 0.11, 0.05], center: [0, 0.72, 0.06]}
  - {type: cylinder, part: pegs, start: [-0.055, 0.695, 0.06], end: [0.055, 0.695, 0.06],
     radius: 0.006, segments: 8}
  - {type: cylinder, part: pegs, start: [-0.055, 0.745, 0.06], end: [0.055, 0.745, 0.06],
     radius: 0.006, segments: 8}
  - {type: torus, part: scroll, axis: [1, 0, 0], center: [0, 0.795, 0.06],
     major_radius: 0.024, minor_radius: 0.012, segments: 16, tube_segments: 8}
  - {type: box, part: bridge, size: [0.09, 0.012, 0.075], center: [0, -0.04, 0.12]}
  - {type: box, part: tailpiece, start: [0, -0.075, 0.1], end: [0, -0.30, 0.088],
     size: [0.06, 0.012]}
  - {type: cylinder, part: strings, start: [0.0405, -0.04, 0.156], end: [0.018, 0.665, 0.1035],
     radius: 0.0012, segments: 6, length_segments: 8, mirror: x}
  - {type: cylinder, part: strings, start: [0.0135, -0.04, 0.156], end: [0.006, 0.665, 0.1035],
     radius: 0.0012, segments: 6, length_segments: 8, mirror: x}
  - {type: cylinder, part: endpin, start: [0, -0.37, 0], end: [0, -0.395, 0],
     radius: 0.014, segments: 12}
  - {type: cylinder, part: endpin, start: [0, -0.39, 0], end: [0, -0.42, 0],
     radius: 0.005, segments: 8}
keypoints:
  - name: scroll
    select: {parts: [scroll]}
  - name: nut
    select: {parts: [nut]}
  - name: neck_heel
    select: {parts: [neck], box: {min: [null, null, null], max: [null, 0.42, null]}}
  - name: body_top
    select: {parts: [body], box: {min: [-0.03, 0.365, null], max: [0.03, null, null]}}
  - name: upper_bout_left
    select: {parts: [body], box: {min: [0.15, 0.18, null], max: [null, 0.27, null]}}
  - name: upper_bout_right
    select: {parts: [body], box: {min: [null, 0.18, null], max: [-0.15, 0.27, null]}}
  - name: waist_left
    select: {parts: [body], box: {min: [0.09, 0.0, null], max: [null, 0.08, null]}}
  - name: waist_right
    select: {parts: [body], box: {min: [null, 0.0, null], max: [-0.09, 0.08, null]}}
  - name: lower_bout_left
    select: {parts: [body], box: {min: [0.19, -0.26, null], max: [null, -0.18, null]}}
  - name: lower_bout_right
    select: {parts: [body], box: {min: [null, -0.26, null], max: [-0.19, -0.18, null]}}
  - name: body_bottom
    select: {parts: [body], box: {min: [-0.03, null, null], max: [0.03, -0.365, null]}}
  - name: endpin
    select: {parts: [endpin], box: {min: [null, null, null], max: [null, -0.415, null]}}
  - name: bridge
    select: {parts: [bridge], box: {min: [null, null, 0.15], max: [null, null, null]}}
  - name: fingerboard_end
    select: {parts: [fingerboard], box: {min: [null, null, null], max: [null, 0.11, null]}}
contact_regions:
  neck: {parts: [neck, fingerboard, nut], box: {min: [null, 0.35, null], max: [null, null, null]}}
  bow_region: {parts: [strings], box: {min: [null, -0.03, null], max: [null, 0.09, null]}}
  knees:
    - {parts: [body], box: {min: [0.17, null, null], max: [null, -0.1, null]}}
    - {parts: [body], box: {min: [null, null, null], max: [-0.17, -0.1, null]}}
  chest: {parts: [body], box: {min: [null, 0.1, null], max: [null, null, -0.07]}}
  endpin: {parts: [endpin]}
symmetry:
  type: none
