# drift::comms_can — SocketCAN endpoints, the mock bus, the frame log and the motor codecs.
add_library(drift_comms_can
  bus_error.cpp
  can_socket.cpp
  cia402.cpp
  frame.cpp
  frame_io.cpp
  frame_log.cpp
  mit_codec.cpp
  mock_bus.cpp)
add_library(drift::comms_can ALIAS drift_comms_can)
target_include_directories(drift_comms_can PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(drift_comms_can PUBLIC drift::base drift::config Threads::Threads)
drift_target_defaults(drift_comms_can)
