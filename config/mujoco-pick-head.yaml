# driftd on the MuJoCo pick-and-place scene (docs/mujoco.md) with the trained DrifOv head
# (models/mujoco-pick, docs/training.md "MuJoCo") in the builtin worker instead of the scripted
# expert. The head sees the cube's ground-truth pose through the `mujoco` feature source
# (docs/mujoco_features.md) and the measured joint positions. Run:
#   build/daemon/driftd --config config/mujoco-pick-head.yaml --sim-speed 4 --duration 5 --report-json /tmp/r.json
# Robot, rates, queue, executor and HAL are those of config/mujoco-pick.yaml (the demonstrations
# were recorded with them); no cameras (the feature source does not read them).
robot:
  name: drift-pick-arm
  # kp / kd / effort / limits must equal the MJCF's actuators and joints (checked at start).
  joints:
    - {name: shoulder_pan,  position_limits: [-2.9, 2.9],  velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 300.0, kd: 20.0}
    - {name: shoulder_lift, position_limits: [-2.0, 2.0],  velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 300.0, kd: 20.0}
    - {name: elbow,         position_limits: [-1.6, 2.6],  velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 40.0, kp: 250.0, kd: 15.0}
    - {name: wrist_1,       position_limits: [-2.8, 2.8],  velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 80.0,  kd: 4.0}
    - {name: wrist_2,       position_limits: [-2.8, 2.8],  velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 80.0,  kd: 4.0}
    - {name: wrist_3,       position_limits: [-3.0, 3.0],  velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 10.0, kp: 40.0,  kd: 2.0}
    - {name: gripper,       position_limits: [0.0, 0.045], velocity_limit: 0.2, acceleration_limit: 4.0,  effort_limit: 15.0, kp: 800.0, kd: 20.0}

rates:
  action_hz: 50        # one chunk row per 20 ms
  ticks_per_step: 20   # executor (and physics) at 1 kHz

rt:
  priority: 80
  cpus: []
  enforce: false
  lock_memory: true

queue:
  shm_name: /driftd-mujoco-head
  horizon: 40          # H rows per chunk (0.8 s)
  capacity: 4
  mode: 0600

executor:
  interpolation: linear
  underrun: decelerate
  decelerate_time_s: 0.2
  overrun_limit: 50
  late_chunk: accept
  fault_state: hold

hal:
  type: mujoco
  mujoco:
    model: ../models/mujoco/pick_place.xml
    seed: 1                  # the cube's start pose; same seed -> bit-identical run
    substeps: 2              # 0.5 ms physics steps
    gravity_compensation: true
    initial_position: [0.0, 0.0, 0.5, 1.07, 0.0, 0.0, 0.04]
    cube_x: [0.38, 0.52]
    cube_y: [0.08, 0.22]
    cube_yaw: 0.6
    cameras: []              # the mujoco feature source reads the truth board, not frames

policy:
  source: builtin
  features: {source: mujoco, image_tokens: 4, text_tokens: 2}   # docs/mujoco_features.md
  builtin:
    planner: head
    model:
      weights: ../models/mujoco-pick/head.safetensors
      stats: ../models/mujoco-pick/stats.json
      threads: 1
    strategy: prefix_copy
    prefix: {policy: delay_margin, margin: 2}
    trigger: {mode: period, period_steps: 5}   # re-plan every 100 ms (closed loop)
    delay: {method: max, window: 16, initial_steps: 6}

telemetry:
  status_period_s: 1.0
