drift_add_gtest(can_driftd_test SOURCES can_driftd_test.cpp LIBS drift::hal_can LABELS integration)
add_dependencies(can_driftd_test driftd driftctl drift-canmotors)
