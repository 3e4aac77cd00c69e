drift_add_gtest(worker_test SOURCES worker_test.cpp LIBS drift::policy drift::hal_sim LABELS unit)
drift_add_gtest(chunk_source_test SOURCES chunk_source_test.cpp LIBS drift::policy LABELS unit)
drift_add_gtest(governor_test SOURCES governor_test.cpp LIBS drift::policy drift::hal_sim LABELS unit)
