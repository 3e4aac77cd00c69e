# driftd and drift-vision on the simulated robot with a camera (run both:
# scripts/run-sim-camera.sh): a synthetic camera and the built-in vision encoder in drift-vision
# (models/vision-demo/, randomly initialised: it shows the data path, not a vision policy) ->
# the shm feature board -> the DrifOv head in driftd -> chunks. docs/vision.md; swap the
# camera source for your device. Every key is documented in docs/config.md and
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
  shm_name: /driftd-sim-camera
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

cameras:                     # docs/cameras.md
  - name: front
    source: {type: pattern}    # or {type: v4l2, device: /dev/video0}, {type: file, path: x.avi}
    width: 640
    height: 480
    fps: 30
    preprocess: {width: 224, height: 224, resize: letterbox}   # = the encoder's image_size
    reopen: {initial_backoff_s: 0.1, max_backoff_s: 2.0}
    max_staleness_s: 0.3       # no request while the newest frame is older than this

policy:
  source: builtin
  features:                    # docs/vision.md
    source: builtin            # sim | builtin | shm (external backbone) | dds (remote backbone)
    instruction: reach the goal
    max_observation_age_s: 0.5
    builtin: {weights: ../models/vision-demo/encoder.safetensors, threads: 1, rate_hz: 15}
  builtin:
    planner: head
    model:
      weights: ../models/sim-demo/head.safetensors
      stats: ../models/sim-demo/stats.json
      threads: 1
    strategy: prefix_copy
    prefix: {policy: delay_margin, margin: 2}
    trigger: {mode: period, period_steps: 5}
    delay: {method: max, window: 16, initial_steps: 6}

telemetry:
  status_period_s: 1.0
