# record/: the MCAP writer/reader, the recorder (an RT-thread producer and a writer thread:
# label tsan) and the replay.
drift_add_gtest(mcap_test SOURCES mcap_test.cpp LIBS drift::record LABELS unit)
drift_add_gtest(recorder_test SOURCES recorder_test.cpp LIBS drift::record drift::hal_sim nlohmann_json::nlohmann_json
                drift_test_alloc LABELS unit tsan)
drift_add_gtest(recording_config_test SOURCES recording_config_test.cpp LIBS drift::config LABELS unit)
drift_add_gtest(truth_channel_test SOURCES truth_channel_test.cpp LIBS drift::record
                nlohmann_json::nlohmann_json drift_test_alloc LABELS unit)
