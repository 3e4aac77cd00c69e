# driftd on a 7-joint arm of MIT-protocol motors (T-Motor AK80-9 / AK70-10) on two CAN buses,
# motor rate 500 Hz. With the interfaces below (mock:<path>) it runs against the simulated
# motors of `drift-canmotors --config config/can-mit.yaml`; on the robot set
# `interface: can0` / `can1` and bring the interfaces up first (docs/can.md):
#   ip link set can0 type can bitrate 1000000 restart-ms 100 && ip link set can0 up
robot:
  name: can-arm-7dof
  joints:
    - {name: j1, position_limits: [-2.5, 2.5], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 18.0, kp: 60.0, kd: 1.5}
    - {name: j2, position_limits: [-1.8, 1.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 18.0, kp: 60.0, kd: 1.5}
    - {name: j3, position_limits: [-2.5, 2.5], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 18.0, kp: 50.0, kd: 1.2}
    - {name: j4, position_limits: [-2.2, 2.2], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 18.0, kp: 50.0, kd: 1.2}
    - {name: j5, position_limits: [-2.5, 2.5], velocity_limit: 4.0, acceleration_limit: 40.0, effort_limit: 12.0, kp: 30.0, kd: 0.8}
    - {name: j6, position_limits: [-1.8, 1.8], velocity_limit: 4.0, acceleration_limit: 40.0, effort_limit: 12.0, kp: 30.0, kd: 0.8}
    - {name: j7, position_limits: [-2.8, 2.8], velocity_limit: 4.0, acceleration_limit: 40.0, effort_limit: 12.0, kp: 20.0, kd: 0.5}

rates:
  action_hz: 50
  ticks_per_step: 10     # executor and motors at 500 Hz

rt:
  priority: 80
  enforce: false
  lock_memory: true

queue:
  shm_name: /driftd-can-mit
  horizon: 40
  capacity: 4

executor:
  interpolation: linear
  underrun: decelerate
  overrun_limit: 50
  fault_state: damp
  damp_kd: 1.0

hal:
  type: can
  # Dynamics of the simulated motors (drift-canmotors); ignored by driftd with hal.type: can.
  sim:
    inertia: 0.02
    damping: 0.05
    initial_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  can:
    reply_timeout_ms: 20       # per motor; a motor silent this long is a fault
    bringup_timeout_ms: 2000
    # The healthy motors' reaction to a fault (a faulted motor is always damped):
    # damp (kp = 0, kd = damp_kd) | hold (joint kp/kd at the measured position) |
    # quick_stop_then_hold (damp to a standstill, then hold) | disable (exit motor mode)
    fault_state: damp          # see above
    damp_kd: 1.0
    bus_off_recovery: latch    # latch | restart (re-enable after the controller restarts)
    error_passive: fault       # fault | warn
    # frame_log: /tmp/driftd-can-frames.log   # candump -L format; replay with canplayer
    buses:
      - {name: bus0, interface: "mock:/tmp/drift-can-mit-bus0.sock", bitrate: 1000000}
      - {name: bus1, interface: "mock:/tmp/drift-can-mit-bus1.sock", bitrate: 1000000}
    motors:
      - {joint: j1, bus: bus0, id: 1, protocol: mit, model: ak80-9}
      - {joint: j2, bus: bus0, id: 2, protocol: mit, model: ak80-9, direction: -1}
      - {joint: j3, bus: bus0, id: 3, protocol: mit, model: ak80-9}
      - {joint: j4, bus: bus0, id: 4, protocol: mit, model: ak80-9, zero_offset: 0.1}
      - {joint: j5, bus: bus1, id: 5, protocol: mit, model: ak70-10}
      - {joint: j6, bus: bus1, id: 6, protocol: mit, model: ak70-10, direction: -1}
      - {joint: j7, bus: bus1, id: 7, protocol: mit, model: ak70-10}

policy:
  source: trajectory
  trajectory:
    file: trajectories/can_arm.csv
    loop: true
    approach_time_s: 0.5

telemetry:
  status_period_s: 1.0
  # dds: {domain_id: 0, rate_hz: 20}   # /diagnostics for ROS 2 tools (docs/telemetry_dds.md)
