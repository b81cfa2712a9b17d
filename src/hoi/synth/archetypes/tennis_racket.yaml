# Tennis racket: butt at -Y, head at +Y (0.685 m), string bed in the XY plane; handle y in [-0.34, -0.14].
category: tennis_racket
archetypes:
  - name: ready_position
    pose: {spine1: [0.2, 0, 0], l_knee: [0.35, 0, 0], r_knee: [0.35, 0, 0], l_hip: [-0.3, 0, 0], r_hip: [-0.3, 0, 0]}
    object: {point: [0, -0.26, 0], at: [-0.02, 0.0, 0.38], rotation: {y: [0, 0.55, 0.85], z: [1, 0, 0]}}
    reach: {r_wrist: {object: [0, -0.27, 0]}, l_wrist: {object: throat_left}}
    poles: {r_wrist: [-1, -1, 0], l_wrist: [1, -1, 0]}
    motion: {period_s: 1.5, object_offset: [0, 0.03, 0]}
  - name: forehand
    object: {point: [0, -0.27, 0], at: [-0.48, 0.12, 0.3], rotation: {y: [-0.55, 0.25, 0.8], z: [0.8, 0, 0.55]}}
    reach: {r_wrist: {object: [0, -0.27, 0]}}
    poles: {r_wrist: [-0.3, -1, -0.5]}
    motion: {period_s: 1.8, joints: {spine3: [0, 0.3, 0], spine2: [0, 0.2, 0]}, object_rotation: [0, 0.8, 0]}
  - name: serve
    object: {point: [0, -0.27, 0], at: [-0.18, 0.85, 0.05], rotation: {y: [-0.15, 0.55, -0.8], z: [1, 0, 0]}}
    reach: {r_wrist: {object: [0, -0.27, 0]}, l_wrist: {body: [0.22, 0.8, 0.3]}}
    poles: {r_wrist: [-1, 0.2, -0.5], l_wrist: [1, 0, 0]}
    motion: {period_s: 2.0, object_rotation: [0.6, 0, 0]}
