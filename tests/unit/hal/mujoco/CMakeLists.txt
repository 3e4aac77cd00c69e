drift_add_gtest(hal_mujoco_test SOURCES mujoco_hal_test.cpp LIBS drift::hal_mujoco drift_test_alloc
                LABELS unit)
drift_add_gtest(hal_mujoco_render_test SOURCES mujoco_render_test.cpp LIBS drift::hal_mujoco
                LABELS unit)
drift_add_gtest(hal_mujoco_truth_board_test SOURCES truth_board_test.cpp LIBS drift::hal_api
                LABELS unit tsan)
