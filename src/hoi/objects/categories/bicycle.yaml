name: bicycle
description: >
  City/road bicycle with 700c wheels (68 cm tyres), 1.02 m wheelbase, flat 60 cm
  handlebar; the front assembly (fork, front wheel, stem, handlebar) steers about the
  head-tube axis (72 deg head angle, 45 mm fork offset).
canonical_frame: >
  Length along Z with the front wheel at +Z, up +Y (the tyres touch the ground plane at
  the bottom of the bounding box), "left" = +X (drivetrain on the right, -X); origin at
  the bounding-box centre. Authoring frame below: ground at y = 0, rear axle at z = 0.
typical_size: 1.70
primitives:
  # ------------------------------------------------------------------ rear wheel (static)
  - &tyre
    {type: torus, part: rear_wheel, axis: [1, 0, 0], center: [0, 0.34, 0],
     major_radius: 0.322, minor_radius: 0.018, segments: 40, tube_segments: 8}
  - {type: cylinder, part: rear_wheel, start: [-0.065, 0.34, 0], end: [0.065, 0.34, 0],
     radius: 0.022, segments: 12}
  - &spokes
    {type: box, part: rear_wheel, size: [0.004, 0.626, 0.004], center: [0, 0.34, 0],
     repeat: {count: 6, angle_deg: 30, axis: [1, 0, 0], point: [0, 0.34, 0]}}
  # ------------------------------------------------------------------ frame (static)
  - {type: cylinder, part: frame, start: [0, 0.62, 0.8817], end: [0, 0.7541, 0.8381],
     radius: 0.02, segments: 12}                                        # head tube
  - {type: cylinder, part: frame, start: [0, 0.7768, 0.265], end: [0, 0.7303, 0.8459],
     radius: 0.016, segments: 12, length_segments: 4}                   # top tube
  - {type: cylinder, part: frame, start: [0, 0.27, 0.42], end: [0, 0.6399, 0.8752],
     radius: 0.02, segments: 12, length_segments: 4}                    # down tube
  - {type: cylinder, part: frame, start: [0, 0.27, 0.42], end: [0, 0.796, 0.2592],
     radius: 0.016, segments: 12, length_segments: 3}                   # seat tube
  - {type: cylinder, part: frame, start: [0.025, 0.27, 0.42], end: [0.06, 0.34, 0.0],
     radius: 0.011, segments: 8, mirror: x}                             # chain stays
  - {type: cylinder, part: frame, start: [0.015, 0.7768, 0.265], end: [0.06, 0.34, 0.0],
     radius: 0.009, segments: 8, mirror: x}                             # seat stays
  - {type: cylinder, part: frame, start: [-0.04, 0.27, 0.42], end: [0.04, 0.27, 0.42],
     radius: 0.022, segments: 12}                                       # bottom-bracket shell
  - {type: cylinder, part: frame, start: [0, 0.7768, 0.265], end: [0, 0.9538, 0.211],
     radius: 0.0135, segments: 10}                                      # seat post
  # ------------------------------------------------------------------ saddle (static)
  - type: extrusion
    part: saddle
    rotate: [90, 0, 0]          # local XY -> world X, Z (nose at +Z); thickness along Y
    center: [0, 0.965, 0.215]
    depth: 0.045
    mirror_x: true
    smooth: 2
    refine: 0.03
    outline: [[0.0, 0.14], [0.018, 0.136], [0.024, 0.10], [0.03, 0.05], [0.05, 0.0],
              [0.068, -0.05], [0.077, -0.09], [0.074, -0.118], [0.055, -0.132], [0.0, -0.136]]
  # ------------------------------------------------------------------ drivetrain (static)
  - {type: cylinder, part: drivetrain, start: [-0.0525, 0.27, 0.42], end: [-0.0475, 0.27, 0.42],
     radius: 0.10, segments: 36}                                        # chainring
  - {type: cylinder, part: drivetrain, start: [-0.082, 0.27, 0.42], end: [0.082, 0.27, 0.42],
     radius: 0.01, segments: 8}                                         # spindle
  - {type: box, part: drivetrain, start: [0.075, 0.27, 0.415], end: [0.075, 0.27, 0.595],
     size: [0.012, 0.03]}                                               # left crank (forward)
  - {type: box, part: drivetrain, start: [-0.075, 0.27, 0.425], end: [-0.075, 0.27, 0.245],
     size: [0.012, 0.03]}                                               # right crank (back)
  - {type: cylinder, part: drivetrain, start: [-0.066, 0.34, 0], end: [-0.036, 0.34, 0],
     radius: 0.04, segments: 20}                                        # cassette
  - {type: box, part: pedal_left, size: [0.09, 0.022, 0.07], center: [0.125, 0.27, 0.58],
     refine: 0.025}
  - {type: box, part: pedal_right, size: [0.09, 0.022, 0.07], center: [-0.125, 0.27, 0.26],
     refine: 0.025}
  # ------------------------------------------------------------------ steerable front
  - <<: *tyre
    part: front_wheel
    center: [0, 0.34, 1.02]
  - {type: cylinder, part: front_wheel, start: [-0.055, 0.34, 1.02], end: [0.055, 0.34, 1.02],
     radius: 0.02, segments: 12}
  - <<: *spokes
    part: front_wheel
    center: [0, 0.34, 1.02]
    repeat: {count: 6, angle_deg: 30, axis: [1, 0, 0], point: [0, 0.34, 1.02]}
  - {type: box, part: fork, size: [0.12, 0.024, 0.045], axis: [0, 0.95106, -0.30902],
     center: [0, 0.6019, 0.8876]}                                       # crown
  - {type: cylinder, part: fork, start: [0.05, 0.6019, 0.8876], end: [0.05, 0.34, 1.02],
     radius: 0.012, segments: 10, mirror: x}                            # blades
  - {type: cylinder, part: fork, start: [0, 0.5829, 0.8938], end: [0, 0.8635, 0.8026],
     radius: 0.0143, segments: 12}                                      # steerer (inside the head tube)
  - {type: cylinder, part: stem, start: [0, 0.8492, 0.8073], end: [0, 0.88, 0.895],
     radius: 0.016, segments: 12}
  - {type: cylinder, part: handlebar, start: [-0.30, 0.88, 0.895], end: [0.30, 0.88, 0.895],
     radius: 0.011, segments: 12, length_segments: 12}
  - {type: cylinder, part: handlebar, start: [0.19, 0.88, 0.895], end: [0.31, 0.88, 0.895],
     radius: 0.016, segments: 12, length_segments: 4, mirror: x}        # grips
articulation:
  steer:                        # positive = front wheel turns towards +X (left)
    type: revolute
    parts: [fork, front_wheel, stem, handlebar]
    axis_point: [0, 0.32609, 0.9772]
    axis_direction: [0, 0.95106, -0.30902]
    limits: [-1.5708, 1.5708]
keypoints:
  - name: rear_wheel_center
    select: {parts: [rear_wheel], near: {point: [0, 0.34, 0], radius: 0.08},
             box: {min: [-0.03, null, null], max: [0.03, null, null]}}
  - name: front_wheel_center
    select: {parts: [front_wheel], near: {point: [0, 0.34, 1.02], radius: 0.08},
             box: {min: [-0.03, null, null], max: [0.03, null, null]}}
  - name: bottom_bracket
    select: {parts: [frame], near: {point: [0, 0.27, 0.42], radius: 0.06},
             box: {min: [-0.045, null, null], max: [0.045, null, null]}}
  - name: saddle_nose
    select: {parts: [saddle], near: {point: [0, 0.965, 0.355], radius: 0.03}}
  - name: saddle_rear
    select: {parts: [saddle], box: {min: [null, null, null], max: [null, null, 0.095]}}
  - name: handlebar_left
    select: {parts: [handlebar], box: {min: [0.29, null, null], max: [null, null, null]}}
  - name: handlebar_right
    select: {parts: [handlebar], box: {min: [null, null, null], max: [-0.29, null, null]}}
  - name: pedal_left
    select: {parts: [pedal_left]}
  - name: pedal_right
    select: {parts: [pedal_right]}
  - name: stem
    select: {parts: [stem]}
contact_regions:
  grip_left: {parts: [handlebar], box: {min: [0.19, null, null], max: [null, null, null]}}
  grip_right: {parts: [handlebar], box: {min: [null, null, null], max: [-0.19, null, null]}}
  saddle: {parts: [saddle]}
  pedal_left: {parts: [pedal_left]}
  pedal_right: {parts: [pedal_right]}
  top_tube: {parts: [frame], box: {min: [-0.03, 0.70, 0.30], max: [0.03, 0.80, 0.80]}}
symmetry:
  type: none
