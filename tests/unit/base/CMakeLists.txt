# drift::base: the SPSC ring (with its two-thread stress test, also run under ThreadSanitizer),
# shm mapping, process liveness, clocks, hashing and the word seqlock.
drift_add_gtest(base_spsc_ring_test SOURCES spsc_ring_test.cpp LIBS drift::base LABELS unit tsan)
drift_add_gtest(base_shm_mapping_test SOURCES shm_mapping_test.cpp LIBS drift::base LABELS unit)
drift_add_gtest(base_process_clock_test SOURCES process_clock_test.cpp LIBS drift::base LABELS unit)
