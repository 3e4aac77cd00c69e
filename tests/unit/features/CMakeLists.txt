drift_add_gtest(features_config_test SOURCES feature_config_test.cpp LIBS drift::policy LABELS unit)
drift_add_gtest(features_pipeline_test SOURCES vision_pipeline_test.cpp LIBS drift::vision
                LABELS unit tsan)
