# The scene this head was trained on (policy.builtin.scene); features: image_tokens 4, text_tokens 2.
goals:
- [0.8, -0.2, 0.6, -0.9, 0.5, 0.3]
- [0.2, 0.4, 1.4, -0.2, -0.6, -0.5]
- [-0.7, -0.1, 0.5, 0.4, 0.3, 0.6]
- [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]
goal_tolerance: 0.05
goal_hold_s: 0.3
task_id: 0
