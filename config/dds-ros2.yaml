# driftd executing a policy on a robot driven by ros2_control, with no ROS installation:
# it publishes std_msgs/Float64MultiArray positions to the forward command controller
# (/forward_position_controller/commands = DDS topic rt/forward_position_controller/commands,
# type std_msgs::msg::dds_::Float64MultiArray_) and reads sensor_msgs/JointState from
# /joint_states (rt/joint_states), matching joints BY NAME. See docs/dds.md.
#
# On the ROS 2 side: rmw_cyclonedds_cpp, the same ROS_DOMAIN_ID as hal.dds.domain_id, a
# joint_state_broadcaster and a forward_command_controller/ForwardCommandController on the
# `position` interface whose `joints` list is hal.dds.ros2.command_joints (in that order).
# As shipped the Cyclone config is loopback-only (drift-ddspeer plays the robot):
#   drift-ddspeer --config config/dds-ros2.yaml &  driftd --config config/dds-ros2.yaml
robot:
  name: ros2-arm-6dof
  joints:
    - {name: shoulder_pan,  position_limits: [-2.9, 2.9], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: shoulder_lift, position_limits: [-2.0, 2.0], velocity_limit: 2.0, acceleration_limit: 20.0, effort_limit: 60.0, kp: 120.0, kd: 4.0}
    - {name: elbow,         position_limits: [-2.8, 2.8], velocity_limit: 2.5, acceleration_limit: 25.0, effort_limit: 40.0, kp: 100.0, kd: 3.5}
    - {name: wrist_1,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_2,       position_limits: [-2.8, 2.8], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 20.0, kp: 60.0,  kd: 2.0}
    - {name: wrist_3,       position_limits: [-3.0, 3.0], velocity_limit: 3.0, acceleration_limit: 30.0, effort_limit: 10.0, kp: 40.0,  kd: 1.5}

rates:
  action_hz: 50
  ticks_per_step: 10   # 500 Hz commands; the controller applies the newest at its own rate

rt:
  priority: 80
  lock_memory: true

queue:
  shm_name: /driftd-ros2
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
    state_timeout_ms: 100             # joint_state_broadcaster usually publishes at 50-100 Hz
    activate_timeout_s: 10
    qos:
      command: {reliability: reliable, depth: 1}   # ros2_control subscribes reliable
      state: {reliability: best_effort, depth: 1}  # matches reliable and best-effort publishers
    ros2:
      controller: forward_position_controller      # -> rt/forward_position_controller/commands
      command_joints: [shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2, wrist_3]

policy:
  source: trajectory
  trajectory:
    file: trajectories/sim_reach.csv
    loop: true
    approach_time_s: 1.0

telemetry:
  status_period_s: 1.0
  dds:                                # ROS 2 tools see driftd: /diagnostics, /drift/status
    domain_id: 0                      # the robot's domain: rt/joint_states is the robot's own
    cyclonedds_config: ../tests/dds/cyclonedds-loopback.xml
    rate_hz: 20
    topics:
      joint_commands: true            # rt/drift/joint_commands (what driftd commands)
