drift_add_gtest(features_config_test SOURCES feature_config_test.cpp LIBS drift::policy LABELS unit)
drift_add_gtest(mujoco_features_test SOURCES mujoco_features_test.cpp LIBS drift::policy
                LABELS unit)
