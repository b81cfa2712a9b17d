name: barbell
description: >
  Olympic barbell, 2.2 m: 28 mm shaft, collars, 50 mm sleeves, one 45 cm plate per side.
canonical_frame: >
  Bar axis along X, origin at the bar centre (bounding-box centre); "left" = +X.
  Y and Z are arbitrary (continuous symmetry about X, plus the end-for-end flip).
typical_size: 2.2
primitives:
  - type: cylinder
    part: bar
    start: [-0.73, 0, 0]
    end: [0.73, 0, 0]
    radius: 0.014
    segments: 16
    length_segments: 30
  - type: cylinder            # collar
    part: sleeve_left
    mirror: x
    mirror_part: sleeve_right
    start: [0.715, 0, 0]
    end: [0.76, 0, 0]
    radius: 0.03
    segments: 24
  - type: cylinder            # sleeve
    part: sleeve_left
    mirror: x
    mirror_part: sleeve_right
    start: [0.75, 0, 0]
    end: [1.1, 0, 0]
    radius: 0.025
    segments: 24
    length_segments: 6
  - type: lathe               # 45 cm plate with a raised hub and a lip
    part: plate_left
    mirror: x
    mirror_part: plate_right
    axis: [1, 0, 0]
    center: [0.81, 0, 0]
    segments: 48
    profile:                  # [radius, local x]
      - [0.0, -0.035]
      - [0.075, -0.035]
      - [0.09, -0.022]
      - [0.205, -0.022]
      - [0.225, -0.028]
      - [0.225, 0.028]
      - [0.205, 0.022]
      - [0.09, 0.022]
      - [0.075, 0.035]
      - [0.0, 0.035]
keypoints:
  - name: end_left
    select: {parts: [sleeve_left], box: {min: [1.099, null, null], max: [null, null, null]}}
  - name: plate_left
    select: {parts: [plate_left]}
  - name: plate_right
    select: {parts: [plate_right]}
  - name: end_right
    select: {parts: [sleeve_right], box: {min: [null, null, null], max: [-1.099, null, null]}}
contact_regions:
  bar_center: {parts: [bar], box: {min: [-0.2, null, null], max: [0.2, null, null]}}
  grip_left: {parts: [bar], box: {min: [0.2, null, null], max: [0.6, null, null]}}
  grip_right: {parts: [bar], box: {min: [-0.6, null, null], max: [-0.2, null, null]}}
  plates: {parts: [plate_left, plate_right]}
symmetry:
  type: rotational
  axis: [1, 0, 0]
  elements:
    - name: flip_ends        # half-turn about Z swaps the ends
      axis: [0, 0, 1]
      angle_deg: 180
      keypoint_permutation: [3, 2, 1, 0]
