drift_add_gtest(config_test SOURCES config_test.cpp LIBS drift::config)
drift_add_gtest(config_sections_test SOURCES sections_test.cpp LIBS drift::config)
drift_add_gtest(config_reload_test SOURCES config_reload_test.cpp LIBS drift_daemon)
drift_add_gtest(config_telemetry_dds_test SOURCES telemetry_dds_test.cpp LIBS drift::config)
