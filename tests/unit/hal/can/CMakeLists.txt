drift_add_gtest(hal_can_config_test SOURCES can_hal_config_test.cpp LIBS drift::hal_can LABELS unit)
# can_hal_test drives the HAL's RT path and its event ring (hal/can/can_events.hpp) against
# the bus threads: label tsan.
drift_add_gtest(hal_can_hal_test SOURCES can_hal_test.cpp LIBS drift::hal_can drift_test_alloc
                LABELS unit tsan)
drift_add_gtest(hal_can_sim_motors_test SOURCES sim_motors_test.cpp LIBS drift::hal_can LABELS unit)
drift_add_gtest(hal_can_feedback_test SOURCES can_feedback_test.cpp LIBS drift::hal_can LABELS unit)
drift_add_gtest(hal_can_reaction_test SOURCES can_reaction_test.cpp LIBS drift::hal_can LABELS unit)
