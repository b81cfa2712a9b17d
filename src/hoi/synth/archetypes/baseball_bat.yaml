# Baseball bat: knob at -Y, barrel at +Y (handle y in [-0.42, -0.02]).
category: baseball_bat
archetypes:
  - name: on_shoulder
    object: {point: [0, -0.3, 0], at: [-0.12, 0.18, 0.25], rotation: {y: [-0.35, 0.55, -0.75], z: [0, 0, 1]}}
    reach: {r_wrist: {object: [0, -0.36, 0]}, l_wrist: {object: [0, -0.27, 0]}}
    poles: {r_wrist: [-0.5, -1, 0], l_wrist: [0.5, -1, 0]}
    motion: {period_s: 3.0, joints: {spine3: [0, 0.1, 0]}}
  - name: mid_swing
    object: {point: [0, -0.3, 0], at: [0.0, 0.12, 0.4], rotation: {y: [0.75, 0.15, 0.65], z: [0, 1, 0]}}
    reach: {r_wrist: {object: [0, -0.36, 0]}, l_wrist: {object: [0, -0.27, 0]}}
    poles: {r_wrist: [-1, -1, 0], l_wrist: [1, -1, 0]}
    motion: {period_s: 2.0, joints: {spine3: [0, 0.25, 0], spine2: [0, 0.15, 0]}, object_rotation: [0, 0.7, 0]}
  - name: batting_stance
    pose: {l_knee: [0.25, 0, 0], r_knee: [0.25, 0, 0], l_hip: [-0.2, 0, 0.1], r_hip: [-0.2, 0, -0.1]}
    object: {point: [0, -0.3, 0], at: [-0.22, 0.38, 0.12], rotation: {y: [-0.15, 0.85, -0.5], z: [0, 0, 1]}}
    reach: {r_wrist: {object: [0, -0.36, 0]}, l_wrist: {object: [0, -0.27, 0]}}
    poles: {r_wrist: [-0.3, -1, -0.3], l_wrist: [0.3, -1, 0]}
    motion: {period_s: 2.5, object_rotation: [0, 0, 0.15]}
