# A ROS 2 package (colcon), not part of drift-rt's own build: copy or link this folder into a
# ROS 2 workspace's src/ and `colcon build --packages-select drift_msgs` to let `ros2 topic echo
# /drift/status` decode driftd's status. The wire form is comms/dds/idl/ros2_msgs.idl.
cmake_minimum_required(VERSION 3.8)
project(drift_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/LatencySummary.msg"
  "msg/Status.msg"
  DEPENDENCIES std_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
