name: skateboard
description: >
  Popsicle skateboard, 80 x 20 cm deck with 18-degree kicks, two trucks, four 54 mm wheels.
canonical_frame: >
  Length along Z with the nose at +Z, up +Y (deck top), width along X ("left" = +X);
  origin at the bounding-box centre. Nose and tail are identical (half-turn symmetry
  about Y).
typical_size: 0.80
primitives:
  - type: intersection          # deck = top-view outline  AND  kicked side profile
    part: deck
    refine: 0.035
    children:
      - type: extrusion         # top view (local XY -> world X, -Z), extruded along world Y
        rotate: [-90, 0, 0]
        depth: 0.2
        mirror_x: true
        outline: [[0.0000, 0.4000], [0.0259, 0.3963], [0.0500, 0.3853], [0.0707, 0.3678],
                  [0.0866, 0.3450], [0.0966, 0.3185], [0.1000, 0.2900], [0.1000, -0.2900],
                  [0.0966, -0.3185], [0.0866, -0.3450], [0.0707, -0.3678], [0.0500, -0.3853],
                  [0.0259, -0.3963], [0.0000, -0.4000]]
      - type: extrusion         # side view (local XY -> world Z, Y), extruded along world X
        rotate: [0, -90, 0]
        depth: 0.3
        outline: [[-0.4200, 0.0580], [-0.3800, 0.0450], [-0.3400, 0.0320], [-0.3000, 0.0190],
                  [-0.2700, 0.0079], [-0.2500, 0.0060], [0.2500, 0.0060], [0.2700, 0.0079],
                  [0.3000, 0.0190], [0.3400, 0.0320], [0.3800, 0.0450], [0.4200, 0.0580],
                  [0.4200, 0.0460], [0.3800, 0.0330], [0.3400, 0.0200], [0.3000, 0.0070],
                  [0.2700, -0.0041], [0.2500, -0.0060], [-0.2500, -0.0060], [-0.2700, -0.0041],
                  [-0.3000, 0.0070], [-0.3400, 0.0200], [-0.3800, 0.0330], [-0.4200, 0.0460]]
  # trucks (front at +Z, rear at -Z): baseplate, hanger block, hanger, axle
  - {type: box, part: truck_front, size: [0.065, 0.008, 0.09], center: [0, -0.009, 0.225]}
  - {type: box, part: truck_front, size: [0.05, 0.035, 0.04], center: [0, -0.03, 0.23]}
  - {type: capsule, part: truck_front, start: [-0.075, -0.05, 0.23], end: [0.075, -0.05, 0.23],
     radius: 0.011, segments: 10, rings: 2}
  - {type: cylinder, part: truck_front, start: [-0.10, -0.05, 0.23], end: [0.10, -0.05, 0.23],
     radius: 0.004, segments: 8}
  - {type: box, part: truck_rear, size: [0.065, 0.008, 0.09], center: [0, -0.009, -0.225]}
  - {type: box, part: truck_rear, size: [0.05, 0.035, 0.04], center: [0, -0.03, -0.23]}
  - {type: capsule, part: truck_rear, start: [-0.075, -0.05, -0.23], end: [0.075, -0.05, -0.23],
     radius: 0.011, segments: 10, rings: 2}
  - {type: cylinder, part: truck_rear, start: [-0.10, -0.05, -0.23], end: [0.10, -0.05, -0.23],
     radius: 0.004, segments: 8}
  # wheels: rounded 54 mm x 32 mm, axis X
  - &wheel
    type: lathe
    part: wheel_front_left
    mirror: x
    mirror_part: wheel_front_right
    axis: [1, 0, 0]
    center: [0.085, -0.05, 0.23]
    segments: 20
    profile: [[0.0, -0.016], [0.021, -0.016], [0.0255, -0.0135], [0.027, -0.008],
              [0.027, 0.008], [0.0255, 0.0135], [0.021, 0.016], [0.0, 0.016]]
  - <<: *wheel
    part: wheel_rear_left
    mirror_part: wheel_rear_right
    center: [0.085, -0.05, -0.23]
keypoints:
  - name: nose
    select: {parts: [deck], box: {min: [null, null, 0.39], max: [null, null, null]}}
  - name: tail
    select: {parts: [deck], box: {min: [null, null, null], max: [null, null, -0.39]}}
  - name: wheel_front_left
    select: {parts: [wheel_front_left]}
  - name: wheel_front_right
    select: {parts: [wheel_front_right]}
  - name: wheel_rear_left
    select: {parts: [wheel_rear_left]}
  - name: wheel_rear_right
    select: {parts: [wheel_rear_right]}
  - name: truck_front
    select: {parts: [truck_front]}
  - name: truck_rear
    select: {parts: [truck_rear]}
contact_regions:
  deck_top: {parts: [deck], normal: {direction: [0, 1, 0], min_dot: 0.7},
             box: {min: [null, -0.001, null], max: [null, null, null]}}
  nose: {parts: [deck], box: {min: [null, null, 0.29], max: [null, null, null]}}
  tail: {parts: [deck], box: {min: [null, null, null], max: [null, null, -0.29]}}
symmetry:
  type: rotational
  elements:
    - name: swap_nose_tail       # half-turn about the up axis
      axis: [0, 1, 0]
      angle_deg: 180
      keypoint_permutation: [1, 0, 5, 4, 3, 2, 7, 6]
