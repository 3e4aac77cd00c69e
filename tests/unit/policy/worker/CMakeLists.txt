drift_add_gtest(worker_test SOURCES worker_test.cpp LIBS drift::policy drift::hal_sim LABELS unit)
