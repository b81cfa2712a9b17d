# Violin: end button at -Y, scroll at +Y (0.6 m), strings face +Z, chin rest at -X.
category: violin
archetypes:
  - name: under_chin
    pose: {head: [0.25, 0.15, 0.3]}
    object: {point: chinrest, at: [0.08, 0.47, 0.08], rotation: {y: [0.5, -0.1, 0.86], z: [0.25, 0.95, -0.1]}}
    reach: {l_wrist: {object: nut}, r_wrist: {object: [0.0, -0.14, 0.08]}}
    poles: {l_wrist: [0.2, -1, 0], r_wrist: [-1, -0.5, -0.3]}
    motion: {period_s: 1.5, joints: {r_shoulder: [0, 0.15, 0.1]}}
  - name: held_at_side
    object: {point: neck_heel, at: [0.38, -0.28, 0.12], rotation: {y: [0.1, -1, 0.3], z: [1, 0, 0]}}
    reach: {l_wrist: {object: neck_heel}}
    poles: {l_wrist: [1, 0, -0.5]}
    motion: {period_s: 2.5, joints: {head: [0, 0.3, 0]}}
