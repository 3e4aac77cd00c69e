# driftd on a robot we control end to end, over drift's own DDS types (drift_native profile):
# drift::msg::NativeCommand on rt/drift/command and drift::msg::NativeState on rt/drift/state,
# both with sequence numbers and source timestamps; the state echoes the last applied command
# (round-trip measurement) and carries robot fault bits. See docs/dds.md.
#   drift-ddspeer --config config/dds-native.yaml &  driftd --config config/dds-native.yaml
robot:
  name: native-arm-6dof
  joints:
    - {name: shoulder_pan,  position_limits: [-2.9, 2.9], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: shoulder_lift, position_limits: [-2.0, 2.0], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: elbow,         position_limits: [-2.8, 2.8], velocity_limit: 2.5, acceleration_limit: 25.0, effort_limit: 40.0, kp: 100.0, kd: 3.5}
    - {name: wrist_1,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_2,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_3,       position_limits: [-3.0, 3.0], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 10.0, kp: 40.0,  kd: 1.5}

rates:
  action_hz: 50
  ticks_per_step: 20   # 1 kHz

rt:
  priority: 80
  lock_memory: true

queue:
  shm_name: /driftd-native
  horizon: 40

executor:
  interpolation: linear
  underrun: decelerate
  fault_state: damp

hal:
  type: dds
  sim:
    initial_position: [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]
    inertia: 0.05
    damping: 0.05
  dds:
    profile: drift_native
    domain_id: 0
    cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml
    state_timeout_ms: 50              # 50 periods at 1 kHz; tighten on a PREEMPT_RT robot PC
    activate_timeout_s: 5
    topics: {command: rt/drift/command, state: rt/drift/state}

policy:
  source: trajectory
  trajectory:
    file: trajectories/sim_reach.csv
    loop: true
    approach_time_s: 1.0

telemetry:
  status_period_s: 1.0
  dds:
    domain_id: 0
    cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml
    rate_hz: 20
    topics: {joint_states: true, joint_commands: true}
