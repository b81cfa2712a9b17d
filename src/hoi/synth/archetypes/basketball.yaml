# Basketball: a 24 cm ball centred at the origin.
category: basketball
archetypes:
  - name: chest_hold
    object: {point: [0, 0, 0], at: [0, 0.2, 0.32]}
    reach: {l_wrist: {object: [0.12, 0, -0.02]}, r_wrist: {object: [-0.12, 0, -0.02]}}
    poles: {l_wrist: [0.5, -1, 0], r_wrist: [-0.5, -1, 0]}
    motion: {period_s: 2.0, object_offset: [0, 0.05, 0.05]}
  - name: dribble
    pose: {spine1: [0.25, 0, 0], l_knee: [0.3, 0, 0], r_knee: [0.3, 0, 0], l_hip: [-0.25, 0, 0], r_hip: [-0.25, 0, 0]}
    object: {point: [0, 0, 0], at: [-0.28, -0.72, 0.38]}
    reach: {r_wrist: {body: [-0.28, -0.22, 0.36]}}
    poles: {r_wrist: [-1, 0, -0.3]}
    motion: {period_s: 0.8, shape: abs_sin, object_offset: [0, 0.38, 0]}
  - name: toss_in_air
    contact: false
    object: {point: [0, 0, 0], at: [0, 1.25, 0.35]}
    reach: {l_wrist: {body: [0.12, 0.8, 0.3]}, r_wrist: {body: [-0.12, 0.8, 0.3]}}
    poles: {l_wrist: [1, 0, -0.5], r_wrist: [-1, 0, -0.5]}
    motion: {period_s: 1.6, shape: abs_sin, object_offset: [0, 0.45, 0.05]}
