# driftd on the simulated robot playing a joint-space trajectory (policy.source: trajectory):
# the runtime without any model, the base config of most integration tests and of the jitter
# benchmark. Every key is documented in docs/config.md.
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
  shm_name: /driftd-sim-trajectory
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
  source: trajectory        # trajectory | builtin | external
  trajectory:
    file: trajectories/sim_reach.csv
    loop: true
    approach_time_s: 1.0

telemetry:
  status_period_s: 1.0
