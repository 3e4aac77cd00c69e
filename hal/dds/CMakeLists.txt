# drift::hal_dds — robots that speak DDS (Unitree low-level, ros2_control, drift native), and
# drift-ddspeer, the test robot that plays each profile's robot side.
add_library(drift_hal_dds
  joint_name_map.cpp
  wire_profile.cpp
  unitree_profile.cpp
  ros2_profile.cpp
  native_profile.cpp
  dds_hal.cpp
  dds_hal_rx.cpp)
add_library(drift::hal_dds ALIAS drift_hal_dds)
target_link_libraries(drift_hal_dds PUBLIC drift::base drift::hal_api drift::comms_dds Threads::Threads)
drift_target_defaults(drift_hal_dds)

add_library(drift_dds_peer peer/dds_peer.cpp)
add_library(drift::dds_peer ALIAS drift_dds_peer)
target_link_libraries(drift_dds_peer PUBLIC drift::base drift::hal_dds drift::hal_sim)
drift_target_defaults(drift_dds_peer)

add_executable(drift-ddspeer peer/ddspeer_main.cpp)
target_link_libraries(drift-ddspeer PRIVATE drift::dds_peer CLI11::CLI11)
drift_target_defaults(drift-ddspeer)
install(TARGETS drift-ddspeer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
