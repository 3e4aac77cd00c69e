# vision/ — the vision process (drift-vision), separate from the RT daemon (docs/vision.md):
# cameras (sensors/), the built-in encoder (encoder/), the glue that pairs frames with
# driftd's robot state and runs the encoder or the DDS bridge (pipeline/), and the boards
# (boards/), the only interface between the two processes.
add_subdirectory(boards)
add_subdirectory(sensors)
add_subdirectory(encoder)

# drift::vision — the process's parts (tests link them): observation writer, encoder loop,
# DDS bridge, and the app that (re)connects to driftd's boards.
add_library(drift_vision
  pipeline/observation_writer.cpp
  pipeline/builtin_source.cpp
  pipeline/dds_bridge.cpp
  pipeline/vision_app.cpp)
add_library(drift::vision ALIAS drift_vision)
target_link_libraries(drift_vision PUBLIC drift::policy drift::sensors drift::boards drift::encoder
                      drift::rt drift::comms_dds)
drift_target_defaults(drift_vision)

add_executable(drift-vision drift_vision_main.cpp)
target_link_libraries(drift-vision PRIVATE drift_vision)
drift_target_defaults(drift-vision)
