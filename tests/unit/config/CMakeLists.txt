drift_add_gtest(config_test SOURCES config_test.cpp LIBS drift::config)
