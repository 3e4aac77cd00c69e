# driftd on a Unitree G1 (29 DoF) over its low-level DDS interface (unitree_hg profile):
# commands on rt/lowcmd (unitree_hg::msg::dds_::LowCmd_), state from rt/lowstate (LowState_),
# both with Unitree's CRC-32. See docs/dds.md.
#
# SAFETY: as shipped this file talks to the loopback-only Cyclone config, i.e. to
#   drift-ddspeer --config config/dds-unitree-g1.yaml
# (the simulated robot). To drive the real robot, point hal.dds.cyclonedds_config at a Cyclone
# XML that selects the network interface wired to the robot (Unitree: 192.168.123.0/24), hang
# the robot in its harness, and put it in low-level (debug) mode first. The joint limits and
# gains below are conservative starting points; check them against your robot's URDF.
robot:
  name: unitree-g1-29dof
  joints:   # order = motor slot order 0..28 of the hg LowCmd_ (hal.dds.unitree.motor_index)
    - {name: left_hip_pitch,        position_limits: [-2.50,  2.80], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 150.0, kd: 2.0}
    - {name: left_hip_roll,         position_limits: [-0.50,  2.90], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 150.0, kd: 2.0}
    - {name: left_hip_yaw,          position_limits: [-2.70,  2.70], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 150.0, kd: 2.0}
    - {name: left_knee,             position_limits: [-0.08,  2.80], velocity_limit: 20.0, acceleration_limit: 60.0, effort_limit: 139.0, kp: 200.0, kd: 4.0}
    - {name: left_ankle_pitch,      position_limits: [-0.87,  0.52], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  50.0, kp:  40.0, kd: 2.0}
    - {name: left_ankle_roll,       position_limits: [-0.26,  0.26], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  50.0, kp:  40.0, kd: 2.0}
    - {name: right_hip_pitch,       position_limits: [-2.50,  2.80], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 150.0, kd: 2.0}
    - {name: right_hip_roll,        position_limits: [-2.90,  0.50], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 150.0, kd: 2.0}
    - {name: right_hip_yaw,         position_limits: [-2.70,  2.70], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 150.0, kd: 2.0}
    - {name: right_knee,            position_limits: [-0.08,  2.80], velocity_limit: 20.0, acceleration_limit: 60.0, effort_limit: 139.0, kp: 200.0, kd: 4.0}
    - {name: right_ankle_pitch,     position_limits: [-0.87,  0.52], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  50.0, kp:  40.0, kd: 2.0}
    - {name: right_ankle_roll,      position_limits: [-0.26,  0.26], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  50.0, kp:  40.0, kd: 2.0}
    - {name: waist_yaw,             position_limits: [-2.60,  2.60], velocity_limit: 32.0, acceleration_limit: 60.0, effort_limit:  88.0, kp: 200.0, kd: 5.0}
    - {name: waist_roll,            position_limits: [-0.52,  0.52], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  50.0, kp: 200.0, kd: 5.0}
    - {name: waist_pitch,           position_limits: [-0.52,  0.52], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  50.0, kp: 200.0, kd: 5.0}
    - {name: left_shoulder_pitch,   position_limits: [-3.00,  2.60], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: left_shoulder_roll,    position_limits: [-1.50,  2.20], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: left_shoulder_yaw,     position_limits: [-2.60,  2.60], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: left_elbow,            position_limits: [-1.00,  2.00], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: left_wrist_roll,       position_limits: [-1.90,  1.90], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: left_wrist_pitch,      position_limits: [-1.60,  1.60], velocity_limit: 22.0, acceleration_limit: 60.0, effort_limit:   5.0, kp:  40.0, kd: 1.0}
    - {name: left_wrist_yaw,        position_limits: [-1.60,  1.60], velocity_limit: 22.0, acceleration_limit: 60.0, effort_limit:   5.0, kp:  40.0, kd: 1.0}
    - {name: right_shoulder_pitch,  position_limits: [-3.00,  2.60], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: right_shoulder_roll,   position_limits: [-2.20,  1.50], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: right_shoulder_yaw,    position_limits: [-2.60,  2.60], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: right_elbow,           position_limits: [-1.00,  2.00], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: right_wrist_roll,      position_limits: [-1.90,  1.90], velocity_limit: 37.0, acceleration_limit: 60.0, effort_limit:  25.0, kp:  40.0, kd: 1.0}
    - {name: right_wrist_pitch,     position_limits: [-1.60,  1.60], velocity_limit: 22.0, acceleration_limit: 60.0, effort_limit:   5.0, kp:  40.0, kd: 1.0}
    - {name: right_wrist_yaw,       position_limits: [-1.60,  1.60], velocity_limit: 22.0, acceleration_limit: 60.0, effort_limit:   5.0, kp:  40.0, kd: 1.0}

rates:
  action_hz: 50        # policy / chunk rows
  ticks_per_step: 10   # executor (and rt/lowcmd) at 500 Hz, Unitree's low-level rate

rt:
  priority: 80
  cpus: []
  lock_memory: true

queue:
  shm_name: /driftd-g1
  horizon: 25

executor:
  interpolation: linear
  underrun: decelerate
  fault_state: damp    # G1 low-level supports damping (kp = 0, kd only) as its safe state
  damp_kd: 2.0

hal:
  type: dds
  sim:                 # used by drift-ddspeer when it plays the robot
    initial_position: [-0.10, 0.00, 0.00, 0.30, -0.20, 0.00, -0.10, 0.00, 0.00, 0.30, -0.20, 0.00, 0.00, 0.00, 0.00, 0.00, 0.20, 0.00, 0.90, 0.00, 0.00, 0.00, 0.00, -0.20, 0.00, 0.90, 0.00, 0.00, 0.00]
    inertia: 0.05
    damping: 0.1
  dds:
    profile: unitree_hg
    domain_id: 0                      # Unitree SDK2 uses domain 0
    cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml   # relative to this file
    state_timeout_ms: 50              # 25 missed lowstate periods at 500 Hz -> kStale
    activate_timeout_s: 5
    command_ring: 8
    max_clock_jump_ms: 100
    foreign_command_writer: fault     # another rt/lowcmd writer (the SDK, a second driftd) = fault
    unitree:
      motor_index: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28]
      mode_pr: 0                      # ankle/waist PR mode; mode_machine is echoed from LowState_

policy:
  source: trajectory
  trajectory:
    file: trajectories/g1_arms.csv
    loop: true
    approach_time_s: 2.0

telemetry:
  status_period_s: 1.0
  dds:                                # /diagnostics and /drift/status only: the robot's
    domain_id: 0                      # domain gets no rt/joint_states unless named here
    cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml
    rate_hz: 20
