drift_add_gtest(chunk_queue_test SOURCES chunk_queue_test.cpp LIBS drift::rt LABELS "unit;tsan")
drift_add_gtest(queue_stress_test SOURCES queue_stress_test.cpp LIBS drift::rt LABELS "stress;tsan")
drift_add_gtest(executor_test SOURCES executor_test.cpp LIBS drift::rt drift::hal_sim drift_test_alloc
                LABELS "unit;tsan")
drift_add_gtest(rt_pieces_test SOURCES rt_pieces_test.cpp LIBS drift::rt drift::hal_sim LABELS "unit;tsan")
drift_add_gtest(rt_shm_name_test SOURCES shm_name_test.cpp LIBS drift::rt LABELS unit)
