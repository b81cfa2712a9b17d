# Bicycle: length along Z (front +Z), up +Y, ground at y = -0.494; saddle top at y = 0.47.
category: bicycle
archetypes:
  - name: riding
    pose: {l_hip: [-1.2, 0, 0], r_hip: [-1.2, 0, 0], spine1: [0.35, 0, 0], spine2: [0.25, 0, 0]}
    object: {point: saddle_nose, at: [0, -0.12, 0.06], articulation: {steer: 0.08}}
    reach: {l_wrist: {object: handlebar_left}, r_wrist: {object: handlebar_right},
            l_ankle: {object: pedal_left}, r_ankle: {object: pedal_right}}
    poles: {l_wrist: [0.3, -1, 0], r_wrist: [-0.3, -1, 0], l_ankle: [0.1, 0.3, 1], r_ankle: [-0.1, 0.3, 1]}
    motion: {period_s: 2.0, joints: {spine1: [0.05, 0.05, 0]}}
  - name: walking_it
    object: {point: [0, 0, 0], at: [-0.55, -0.44, 0.2], articulation: {steer: 0.25}}
    reach: {r_wrist: {object: handlebar_left}}
    poles: {r_wrist: [-0.5, -1, -0.5]}
    motion: {period_s: 1.2, joints: {l_hip: [-0.3, 0, 0], r_hip: [0.3, 0, 0]}}
  - name: standing_astride
    object: {point: saddle_nose, at: [0, -0.08, -0.22], articulation: {steer: -0.12}}
    reach: {l_wrist: {object: handlebar_left}, r_wrist: {object: handlebar_right},
            l_ankle: {body: [0.3, -0.82, 0.0]}, r_ankle: {body: [-0.3, -0.82, 0.0]}}
    poles: {l_wrist: [0.3, -1, 0], r_wrist: [-0.3, -1, 0]}
    motion: {period_s: 3.0, joints: {head: [0, 0.3, 0]}}
