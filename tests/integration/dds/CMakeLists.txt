# driftd + drift-ddspeer as separate processes on the loopback-only Cyclone config.
drift_add_gtest(integration_driftd_dds_test SOURCES driftd_dds_test.cpp LIBS drift::comms_dds LABELS integration)
target_compile_definitions(integration_driftd_dds_test PRIVATE
  DRIFT_BINARY_DIR_STR="${PROJECT_BINARY_DIR}"
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
add_dependencies(integration_driftd_dds_test driftd driftctl drift-ddspeer)
# The DDS robot boundary (docs/safety.md): faults injected by drift-ddspeer into the state.
drift_add_gtest(integration_driftd_dds_safety_test SOURCES driftd_dds_safety_test.cpp LABELS integration)
target_compile_definitions(integration_driftd_dds_safety_test PRIVATE
  DRIFT_BINARY_DIR_STR="${PROJECT_BINARY_DIR}"
  DRIFT_SOURCE_DIR_STR="${PROJECT_SOURCE_DIR}"
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
add_dependencies(integration_driftd_dds_safety_test driftd driftctl drift-ddspeer)
# The scheduling of driftd's threads (its own and Cyclone's), read from /proc by another process.
drift_add_gtest(integration_driftd_dds_threads_test SOURCES driftd_dds_threads_test.cpp
                LIBS drift::comms_dds LABELS integration)
target_compile_definitions(integration_driftd_dds_threads_test PRIVATE
  DRIFT_BINARY_DIR_STR="${PROJECT_BINARY_DIR}"
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
add_dependencies(integration_driftd_dds_threads_test driftd drift-ddspeer)
