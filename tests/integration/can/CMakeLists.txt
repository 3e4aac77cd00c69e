drift_add_gtest(can_driftd_test SOURCES can_driftd_test.cpp LIBS drift::hal_can LABELS integration)
add_dependencies(can_driftd_test driftd driftctl drift-canmotors)
drift_add_gtest(can_keepalive_test SOURCES can_keepalive_test.cpp LIBS drift::hal_can
                LABELS integration tsan)
add_dependencies(can_keepalive_test drift-canmotors)
