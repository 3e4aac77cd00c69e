# drift-vision's pipeline against driftd's side of the boards (policy/features/board_features):
# real capture threads write the observation board through ObservationWriter, paired with the
# state board; the provider hands features out only when frames and features are fresh.
drift_add_gtest(vision_pipeline_test SOURCES pipeline_test.cpp LIBS drift::vision drift::policy
                LABELS unit tsan)
