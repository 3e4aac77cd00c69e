# driftd on the simulated robot with the trained DrifOv head (models/sim-demo/) in the
# asynchronous inference worker: the default instance, run by the README's first command and
# by CI. Every key is documented in docs/config.md and
# docs/inference.md.
robot:
  name: sim-arm-6dof
  joints:
    - {name: shoulder_pan,  position_limits: [-2.9, 2.9], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: shoulder_lift, position_limits: [-2.0, 2.0], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: elbow,         position_limits: [-2.8, 2.8], velocity_limit: 2.5, acceleration_limit: 25.0, effort_limit: 40.0, kp: 100.0, kd: 3.5}
    - {name: wrist_1,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_2,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_3,       position_limits: [-3.0, 3.0], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 10.0, kp: 40.0,  kd: 1.5}

rates:
  action_hz: 50        # one chunk row per 20 ms
  ticks_per_step: 20   # executor at 1 kHz

rt:
  priority: 80
  cpus: []             # pin the executor, e.g. [1]; empty = no pinning
  enforce: false       # true: refuse to start without SCHED_FIFO and mlockall
  lock_memory: true

queue:
  shm_name: /driftd-sim
  horizon: 40          # H rows per chunk (0.8 s)
  capacity: 4
  mode: 0600

executor:
  interpolation: linear     # hold | linear | cubic
  underrun: decelerate      # hold | decelerate | damp
  decelerate_time_s: 0.2
  overrun_limit: 50
  late_chunk: accept        # accept | reject
  fault_state: hold

hal:
  type: sim
  sim:
    seed: 7
    initial_position: [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]
    inertia: 0.05
    damping: 0.05
    position_noise: 0.0005
    velocity_noise: 0.005
    command_latency_ticks: 1

policy:
  source: builtin
  features: {source: sim, image_tokens: 4, text_tokens: 2}   # docs/sim_features.md
  builtin:
    planner: head
    model:
      weights: ../models/sim-demo/head.safetensors
      stats: ../models/sim-demo/stats.json
      threads: 1
    scene:                 # the scene the head was trained on (models/sim-demo/scene.yaml)
      goals:
      - [0.8, -0.2, 0.6, -0.9, 0.5, 0.3]
      - [0.2, 0.4, 1.4, -0.2, -0.6, -0.5]
      - [-0.7, -0.1, 0.5, 0.4, 0.3, 0.6]
      - [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]
      goal_tolerance: 0.05
      goal_hold_s: 0.3
      task_id: 0
    strategy: prefix_copy   # prefix_copy | replace | blend | ensemble | drop_delay
    prefix: {policy: delay_margin, margin: 2}
    trigger: {mode: period, period_steps: 5}   # re-plan every 100 ms (closed loop)
    delay: {method: max, window: 16, initial_steps: 6}

telemetry:
  status_period_s: 1.0
  # DDS telemetry for ROS 2 tools, with any HAL (docs/telemetry_dds.md): uncomment to publish
  # rt/diagnostics and rt/drift/status (and, when named, the joint states) at rate_hz.
  # dds:
  #   domain_id: 0
  #   cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml
  #   rate_hz: 20
  #   topics: {joint_states: true, joint_commands: true, status: true, diagnostics: true}
