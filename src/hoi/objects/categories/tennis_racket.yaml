name: tennis_racket
description: >
  Adult tennis racket, 68.5 cm: oval head (26 x 33 cm outside) with a string bed,
  open V throat and an octagonal grip.
canonical_frame: >
  Long axis +Y from the butt (-Y) to the head tip (+Y); the string bed lies in the XY
  plane (face normal Z); "left" = +X; origin at the bounding-box centre.
typical_size: 0.685
primitives:
  - type: sweep                 # head frame: oval centre line, rectangular section
    part: head
    path: {ellipse: [0.117, 0.155], segments: 56}
    section: {rect: [0.016, 0.024]}
    center: [0, 0.522, 0]
  - type: extrusion             # string bed as a thin slab overlapping the frame
    part: strings
    outline: {ellipse: [0.112, 0.150], segments: 48}
    depth: 0.003
    center: [0, 0.522, 0]
  - type: cylinder              # throat arm
    part: throat
    mirror: x
    start: [0.008, 0.17, 0]
    end: [0.062, 0.392, 0]
    radius: 0.0095
    segments: 12
    length_segments: 4
  - type: cylinder              # octagonal grip
    part: handle
    start: [0, 0.012, 0]
    end: [0, 0.205, 0]
    radius: 0.0165
    segments: 8
    phase_deg: 22.5
    length_segments: 12
  - type: cylinder              # butt cap
    part: butt
    start: [0, 0.0, 0]
    end: [0, 0.016, 0]
    radius: 0.0185
    segments: 8
    phase_deg: 22.5
keypoints:
  - name: head_top
    select: {parts: [head], near: {point: [0, 0.685, 0], radius: 0.03}}
  - name: head_left
    select: {parts: [head], near: {point: [0.125, 0.522, 0], radius: 0.03}}
  - name: head_right
    select: {parts: [head], near: {point: [-0.125, 0.522, 0], radius: 0.03}}
  - name: throat_left
    select: {parts: [throat], box: {min: [0.0, null, null], max: [null, null, null]}}
  - name: throat_right
    select: {parts: [throat], box: {min: [null, null, null], max: [0.0, null, null]}}
  - name: handle_top
    select: {parts: [handle], box: {min: [null, 0.19, null], max: [null, null, null]}}
  - name: butt
    select: {parts: [butt], box: {min: [null, null, null], max: [null, 0.0005, null]}}
contact_regions:
  handle: {parts: [handle, butt]}
  throat: {parts: [throat]}
symmetry:
  type: rotational
  elements:
    - name: flip_face          # half-turn about the long axis swaps the two faces
      axis: [0, 1, 0]
      angle_deg: 180
      keypoint_permutation: [0, 2, 1, 4, 3, 5, 6]
