name: baseball_bat
description: >
  Adult wood baseball bat, 84 cm (33 in): knob, 2.5 cm handle tapering to a 6.6 cm barrel.
canonical_frame: >
  Long axis +Y from the knob (-Y) to the barrel end (+Y); origin at the bounding-box
  centre (on the axis, mid-length). X and Z are arbitrary (continuous symmetry about Y).
typical_size: 0.84
primitives:
  # one surface of revolution, split into knob / handle / barrel parts by region
  - type: lathe
    part: barrel
    segments: 24
    max_edge: 0.03
    profile:             # [radius, y] from the knob end to the barrel end
      - [0.0, 0.0]
      - [0.019, 0.0]
      - [0.0215, 0.005]
      - [0.0205, 0.011]
      - [0.016, 0.016]
      - [0.0128, 0.022]
      - [0.0125, 0.05]
      - [0.0125, 0.25]
      - [0.0135, 0.32]
      - [0.0160, 0.40]
      - [0.0205, 0.47]
      - [0.0262, 0.54]
      - [0.0305, 0.60]
      - [0.0325, 0.66]
      - [0.0330, 0.72]
      - [0.0330, 0.80]
      - [0.0318, 0.826]
      - [0.0280, 0.837]
      - [0.0200, 0.840]
      - [0.0, 0.840]
    regions:
      - {part: knob, box: {min: [null, null, null], max: [null, 0.0175, null]}}
      - {part: handle, box: {min: [null, null, null], max: [null, 0.40, null]}}
keypoints:
  - name: knob_end
    select: {parts: [knob], box: {min: [null, null, null], max: [null, 0.001, null]}}
  - name: barrel_end
    select: {parts: [barrel], box: {min: [null, 0.839, null], max: [null, null, null]}}
contact_regions:
  handle: {parts: [handle]}
  knob: {parts: [knob]}
  barrel: {parts: [barrel], box: {min: [null, 0.55, null], max: [null, null, null]}}
symmetry:
  type: rotational
  axis: [0, 1, 0]
