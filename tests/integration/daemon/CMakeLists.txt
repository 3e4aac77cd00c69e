drift_add_gtest(driftd_test SOURCES driftd_test.cpp LIBS drift::rt LABELS integration)
add_dependencies(driftd_test driftd)
drift_add_gtest(driftd_config_check_test SOURCES config_check_test.cpp LIBS drift::config
                LABELS integration)
add_dependencies(driftd_config_check_test driftd)
