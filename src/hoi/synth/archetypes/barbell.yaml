# Barbell: bar along the object's X (ends at +-1.1 m). Hands grip the bar at +-0.28 m.
category: barbell
archetypes:
  - name: overhead_press
    object: {point: [0, 0, 0], at: [0, 0.82, 0.02]}
    reach: {l_wrist: {object: [0.3, 0, 0]}, r_wrist: {object: [-0.3, 0, 0]}}
    poles: {l_wrist: [1, -0.5, -0.3], r_wrist: [-1, -0.5, -0.3]}
    motion: {period_s: 2.5, object_offset: [0, 0.12, 0]}
  - name: front_rack
    object: {point: [0, 0, 0], at: [0, 0.33, 0.2]}
    reach: {l_wrist: {object: [0.26, 0, 0]}, r_wrist: {object: [-0.26, 0, 0]}}
    poles: {l_wrist: [0.3, -1, 0.5], r_wrist: [-0.3, -1, 0.5]}
    motion: {period_s: 3.0, joints: {l_hip: [-0.35, 0, 0], r_hip: [-0.35, 0, 0], l_knee: [0.6, 0, 0], r_knee: [0.6, 0, 0]},
             object_offset: [0, -0.12, 0]}
  - name: deadlift_hang
    pose: {spine1: [0.2, 0, 0]}
    object: {point: [0, 0, 0], at: [0, -0.1, 0.22]}
    reach: {l_wrist: {object: [0.24, 0, 0]}, r_wrist: {object: [-0.24, 0, 0]}}
    poles: {l_wrist: [1, 0, -0.5], r_wrist: [-1, 0, -0.5]}
    motion: {period_s: 3.0, joints: {spine1: [0.35, 0, 0], l_hip: [-0.2, 0, 0], r_hip: [-0.2, 0, 0]},
             object_offset: [0, -0.22, 0.08]}
