# Round-trip benchmark robot: 12 joints on the drift native profile, loopback-only Cyclone.
robot:
  name: dds-bench
  joints:
    - {name: j0,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j1,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j2,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j3,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j4,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j5,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j6,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j7,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j8,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j9,  position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j10, position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
    - {name: j11, position_limits: [-2.0, 2.0], velocity_limit: 5.0, effort_limit: 50.0, kp: 60.0, kd: 2.0}
rates: {action_hz: 50, ticks_per_step: 20}
queue: {shm_name: /drift-dds-bench, horizon: 20}
hal:
  type: dds
  sim: {inertia: 0.02, damping: 0.05}
  dds:
    profile: drift_native
    domain_id: 151
    cyclonedds_config: ../../dds/cyclonedds-loopback.xml
    state_timeout_ms: 100
    command_ring: 8
policy:
  source: trajectory
  trajectory: {file: unused.csv}
