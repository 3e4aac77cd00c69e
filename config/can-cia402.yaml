# driftd on a 3-axis gantry of CiA 402 servo drives in cyclic synchronous position (CSP) on one
# CAN bus at 500 Hz: every tick the HAL sends RPDO1 (controlword + target position) to each
# drive and one SYNC; the drives answer with TPDO1 (statusword + position) and TPDO2 (velocity +
# torque). Simulated by `drift-canmotors --config config/can-cia402.yaml`; on hardware set
# `interface: can0` (docs/can.md) and map the PDOs of your drives as described there.
robot:
  name: gantry-3axis
  joints:
    - {name: x, position_limits: [-3.0, 3.0], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 30.0, kp: 150.0, kd: 4.0}
    - {name: y, position_limits: [-3.0, 3.0], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 30.0, kp: 150.0, kd: 4.0}
    - {name: z, position_limits: [-1.5, 1.5], velocity_limit: 1.5, acceleration_limit: 15.0, effort_limit: 20.0, kp: 120.0, kd: 3.0}

rates:
  action_hz: 50
  ticks_per_step: 10   # 500 Hz SYNC

queue:
  shm_name: /driftd-can-cia402
  horizon: 40
  capacity: 4

executor:
  interpolation: linear
  underrun: decelerate
  overrun_limit: 50
  fault_state: hold

hal:
  type: can
  sim:                 # dynamics of the simulated drives (drift-canmotors)
    inertia: 0.05
    damping: 0.2
    initial_position: [0.0, 0.0, 0.0]
  can:
    reply_timeout_ms: 20
    bringup_timeout_ms: 3000
    # The healthy drives' reaction to a fault: damp = quick stop held until standstill, then
    # disable voltage (the brake holds a vertical axis) | quick_stop_then_hold = quick stop
    # held until standstill, then operation enabled at the measured position | hold
    fault_state: damp          # see above
    buses:
      - {name: bus0, interface: "mock:/tmp/drift-can-cia402-bus0.sock", bitrate: 1000000}
    motors:
      # counts_per_rad: 2^17 counts per motor revolution / (2 pi); gear_ratio: motor rad / joint rad.
      - {joint: x, bus: bus0, id: 1, protocol: cia402, counts_per_rad: 20860.76, gear_ratio: 10.0, heartbeat_timeout_ms: 300}
      - {joint: y, bus: bus0, id: 2, protocol: cia402, counts_per_rad: 20860.76, gear_ratio: 10.0, heartbeat_timeout_ms: 300}
      - {joint: z, bus: bus0, id: 3, protocol: cia402, counts_per_rad: 20860.76, gear_ratio: 5.0, direction: -1, heartbeat_timeout_ms: 300}

policy:
  source: trajectory
  trajectory:
    file: trajectories/can_gantry.csv
    loop: true
    approach_time_s: 0.5
