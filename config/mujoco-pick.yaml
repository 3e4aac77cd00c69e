# driftd on a MuJoCo pick-and-place scene (docs/mujoco.md): a 6-joint arm with a parallel gripper
# (models/mujoco/pick_place.xml), stepped in lock-step with the executor at 1 kHz, and the
# scripted expert as the chunk source. Run:
#   build/daemon/driftd --config config/mujoco-pick.yaml --duration 20 --report-json /tmp/r.json
# (--sim-speed 4 runs it four times faster than real time). The report's "mujoco" object says
# whether the cube ended in the target region, and counts the contacts.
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
  shm_name: /driftd-mujoco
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
    cameras:                 # rendered offscreen (EGL surfaceless) into the observation board
      - {name: scene, fps: 10, width: 224, height: 224}
      - {name: wrist, fps: 10, width: 224, height: 224}

policy:
  source: mujoco_expert
  mujoco_expert: {speed: 1.0}

telemetry:
  status_period_s: 1.0
