drift_add_gtest(chunk_queue_test SOURCES chunk_queue_test.cpp LIBS drift::rt LABELS "unit;tsan")
drift_add_gtest(lease_test SOURCES lease_test.cpp LIBS drift::rt LABELS "unit;tsan")
drift_add_gtest(chunk_validation_test SOURCES chunk_validation_test.cpp LIBS drift::rt drift::hal_sim
                LABELS "unit;tsan")
drift_add_gtest(queue_stress_test SOURCES queue_stress_test.cpp LIBS drift::rt LABELS "stress;tsan")
drift_add_gtest(executor_test SOURCES executor_test.cpp LIBS drift::rt drift::hal_sim drift_test_alloc
                LABELS "unit;tsan")
drift_add_gtest(rt_pieces_test SOURCES rt_pieces_test.cpp LIBS drift::rt drift::hal_sim LABELS "unit;tsan")
add_subdirectory(spsc)
