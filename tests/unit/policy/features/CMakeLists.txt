drift_add_gtest(features_config_test SOURCES feature_config_test.cpp LIBS drift::policy LABELS unit)
