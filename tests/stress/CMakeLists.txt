# Stress tests (label stress): concurrent types driven flat out, and writers killed
# mid-publish. Kept apart from the unit tests; all of them also run under ThreadSanitizer.
drift_add_gtest(queue_stress_test SOURCES rt/queue_stress_test.cpp LIBS drift::rt LABELS stress tsan)
drift_add_gtest(comms_dds_latest_board_stress_test SOURCES comms/dds/latest_board_stress_test.cpp
                LIBS drift::comms_dds LABELS stress tsan)
