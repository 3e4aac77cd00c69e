drift_add_gtest(driftd_test SOURCES driftd_test.cpp LIBS drift::rt LABELS integration)
add_dependencies(driftd_test driftd)
