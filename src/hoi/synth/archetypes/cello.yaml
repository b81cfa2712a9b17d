# Cello: endpin at -Y, scroll at +Y (1.25 m), strings face +Z.
category: cello
archetypes:
  - name: seated_play
    pose: {l_hip: [-1.45, 0, 0.2], r_hip: [-1.45, 0, -0.2], head: [0.15, 0.2, 0]}
    object: {point: endpin, at: [0.05, -0.5, 0.6], rotation: {y: [0.04, 0.92, -0.4], z: [0, 0.4, -0.92]}}
    reach: {l_wrist: {object: nut}, r_wrist: {object: [-0.3, -0.24, 0.1]},
            l_ankle: {body: [0.3, -0.5, 0.42]}, r_ankle: {body: [-0.3, -0.5, 0.42]}}
    poles: {l_wrist: [1, -0.5, 0], r_wrist: [-1, -1, 0], l_ankle: [0, 1, 1], r_ankle: [0, 1, 1]}
    motion: {period_s: 2.0, object_rotation: [0, 0, 0.03], joints: {spine3: [0, 0.08, 0]}}
  - name: standing_hold
    object: {point: endpin, at: [0.34, -0.92, 0.12], rotation: {y: [-0.1, 1, 0], z: [0, 0, 1]}}
    reach: {l_wrist: {object: nut}}
    poles: {l_wrist: [1, -1, 0]}
    motion: {period_s: 3.0, joints: {head: [0, 0.25, 0]}}
