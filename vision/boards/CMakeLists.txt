# drift::boards — the shared-memory observation board and feature board: the interface between
# drift-vision (cameras, encoder, DDS bridge) and driftd (the inference worker), also read and
# written by backbone processes (tools/drift_vision.py). It links no OpenCV and nothing above
# config/, so that both processes link it and driftd stays free of camera libraries.
add_library(drift_boards
  board_common.cpp
  observation_board.cpp
  feature_board.cpp)
add_library(drift::boards ALIAS drift_boards)
target_link_libraries(drift_boards PUBLIC drift::base drift::config Threads::Threads rt)
target_include_directories(drift_boards PUBLIC ${PROJECT_SOURCE_DIR})
drift_target_defaults(drift_boards)
# The word-wise payload copies are meant to run at memcpy speed.
target_compile_options(drift_boards PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
