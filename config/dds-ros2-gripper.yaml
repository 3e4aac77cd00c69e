# A ros2_control arm as joint_state_broadcaster publishes it by default: every joint of the
# robot, the gripper's too (`gripper_finger_joint`, which driftd does not drive), and NaN in
# the effort interface because the hardware has no effort sensing. driftd maps the arm's
# joints by name and ignores the gripper (one log line lists it); it uses the position and
# velocity interfaces only (hal.dds.state_interfaces), so the NaN effort is ignored, while a
# NaN position or velocity drops the sample and latches a fault naming the joint. See
# docs/dds.md and docs/safety.md.
#
# As shipped the Cyclone config is loopback-only; drift-ddspeer plays that robot:
#   drift-ddspeer --config config/dds-ros2-gripper.yaml --extra-joint gripper_finger_joint \
#                 --fault nan-effort &
#   driftd --config config/dds-ros2-gripper.yaml
robot:
  name: ros2-arm-gripper
  joints:
    - {name: shoulder_pan,  position_limits: [-2.9, 2.9], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: shoulder_lift, position_limits: [-2.0, 2.0], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: elbow,         position_limits: [-2.8, 2.8], velocity_limit: 2.5, acceleration_limit: 25.0, effort_limit: 40.0, kp: 100.0, kd: 3.5}
    - {name: wrist_1,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_2,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_3,       position_limits: [-3.0, 3.0], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 10.0, kp: 40.0,  kd: 1.5}

rates:
  action_hz: 50
  ticks_per_step: 10   # 500 Hz commands

rt:
  priority: 80
  lock_memory: true

queue:
  shm_name: /driftd-ros2-gripper
  horizon: 40

executor:
  interpolation: linear
  underrun: decelerate
  fault_state: hold    # a position interface cannot damp: the safe state holds the pose

hal:
  type: dds
  sim:                 # drift-ddspeer's simulated robot
    initial_position: [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]
    inertia: 0.05
    damping: 0.05
  dds:
    profile: ros2_control
    domain_id: 0                      # = ROS_DOMAIN_ID
    cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml
    state_timeout_ms: 100
    activate_timeout_s: 10
    state_interfaces: [position, velocity]   # no effort sensing: its NaN is ignored
    feedback:
      position_margin: 0.2   # rad beyond the joint limits before a state is refused
      velocity_factor: 3.0   # |velocity| up to 3 x velocity_limit
      command_bound: 0.1     # rad: first command after activation / a robot's return
    threads:
      priority: 79           # SCHED_FIFO, below the executor (rt.priority 80)
      cyclone_priority: 78   # Cyclone's recv, tev, dq.*, xmit.user, lease: below those two
      cyclone: {gc: 1}       # Cyclone's garbage collector: lowest RT priority
    qos:
      command: {reliability: reliable, depth: 1}
      state: {reliability: best_effort, depth: 1}
    ros2:
      controller: forward_position_controller
      command_joints: [shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2, wrist_3]

policy:
  source: trajectory
  trajectory:
    file: trajectories/sim_reach.csv
    loop: true
    approach_time_s: 1.0

telemetry:
  status_period_s: 1.0
