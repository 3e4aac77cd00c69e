# Observation and feature boards (issue 8): concurrent types, label tsan.
drift_add_gtest(observation_board_test SOURCES observation_board_test.cpp board_malformed_test.cpp
                LIBS drift::boards LABELS unit tsan)
drift_add_gtest(feature_board_test SOURCES feature_board_test.cpp LIBS drift::boards drift_test_alloc
                LABELS unit tsan)
drift_add_gtest(boards_stress_test SOURCES boards_stress_test.cpp LIBS drift::boards
                LABELS stress tsan)

# C++ <-> Python (tools/drift_vision.py) round trip: the helper plays the daemon.
add_executable(boards_py_helper boards_py_helper.cpp)
target_link_libraries(boards_py_helper PRIVATE drift::boards)
target_include_directories(boards_py_helper PRIVATE ${PROJECT_SOURCE_DIR})
drift_target_defaults(boards_py_helper)
add_test(NAME drift_vision_py
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_drift_vision.py
                 $<TARGET_FILE:boards_py_helper>)
set_tests_properties(drift_vision_py PROPERTIES LABELS unit TIMEOUT 60)
