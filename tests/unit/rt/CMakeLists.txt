# rt/: the chunk queue, state board, executor, log ring and the lease are concurrent types
# (label tsan: scripts/test.sh runs them under ThreadSanitizer).
drift_add_gtest(chunk_queue_test SOURCES chunk_queue_test.cpp LIBS drift::rt LABELS unit tsan)
drift_add_gtest(lease_test SOURCES lease_test.cpp LIBS drift::rt LABELS unit tsan)
drift_add_gtest(chunk_validation_test SOURCES chunk_validation_test.cpp LIBS drift::rt drift::hal_sim
                LABELS unit tsan)
drift_add_gtest(executor_test SOURCES executor_test.cpp LIBS drift::rt drift::hal_sim drift_test_alloc
                LABELS unit tsan)
drift_add_gtest(rt_pieces_test SOURCES rt_pieces_test.cpp LIBS drift::rt LABELS unit)
drift_add_gtest(rt_shm_name_test SOURCES shm_name_test.cpp LIBS drift::rt LABELS unit)
drift_add_gtest(rt_log_ring_test SOURCES log_ring_test.cpp LIBS drift::rt LABELS unit tsan)
drift_add_gtest(incremental_validation_test SOURCES incremental_validation_test.cpp LIBS drift::rt
                LABELS unit tsan)
drift_add_gtest(rt_hal_counter_export_test SOURCES hal_counter_export_test.cpp LIBS drift::rt drift::hal_sim
                LABELS unit)
