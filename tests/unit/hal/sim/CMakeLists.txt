drift_add_gtest(hal_sim_robot_test SOURCES sim_robot_test.cpp LIBS drift::hal_sim LABELS unit)
