# Skateboard: length along Z (nose +Z), deck top +Y at y = 0.057, wheels at y = -0.037.
category: skateboard
archetypes:
  - name: riding_sideways
    pose: {spine1: [0.15, 0.3, 0], l_shoulder: [0, 0, -0.3], r_shoulder: [0, 0, 0.3]}
    object: {point: [0, -0.064, 0], at: [0, -1.02, 0.05], rotation: {z: [1, 0, 0], y: [0, 1, 0]}}
    reach: {l_ankle: {object: [0, 0.14, 0.2]}, r_ankle: {object: [0, 0.14, -0.2]}}
    poles: {l_ankle: [0.3, 0, 1], r_ankle: [-0.3, 0, 1]}
    motion: {period_s: 3.0, joints: {spine1: [0.1, 0.1, 0]}}
  - name: carry_at_side
    object: {point: [0, 0, 0], at: [-0.36, -0.32, 0.05], rotation: {z: [0, -1, 0.1], y: [-1, 0, 0]}}
    reach: {r_wrist: {object: [0, 0.06, 0.12]}}
    poles: {r_wrist: [-1, 0, -0.3]}
    motion: {period_s: 1.2, joints: {l_hip: [-0.25, 0, 0], r_hip: [0.25, 0, 0]}}
  - name: push_off
    pose: {spine1: [0.2, 0, 0]}
    object: {point: [0, -0.064, 0], at: [0.12, -1.0, 0.12]}
    reach: {l_ankle: {object: [0, 0.14, 0.12]}, r_ankle: {body: [-0.16, -0.86, -0.15]}}
    poles: {l_ankle: [0, 0, 1], r_ankle: [0, 0, 1]}
    motion: {period_s: 1.5, joints: {spine1: [0.08, 0, 0]}}
