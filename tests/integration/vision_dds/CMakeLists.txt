# Features over DDS (issue 8): VisionObservationPublisher -> drift-ddsbackbone (a child process)
# -> VisionFeatureSubscriber, malformed features from a raw writer, the tool's bench mode; all on
# the loopback-only Cyclone config.
drift_add_gtest(integration_vision_dds_test SOURCES vision_dds_test.cpp LIBS drift::comms_dds
                LABELS integration)
target_compile_definitions(integration_vision_dds_test PRIVATE
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml"
  DRIFT_DDS_BACKBONE_BIN="$<TARGET_FILE:drift-ddsbackbone>")
add_dependencies(integration_vision_dds_test drift-ddsbackbone)
