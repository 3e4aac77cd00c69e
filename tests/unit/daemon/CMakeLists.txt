# daemon/ unit tests (the parts that need no running driftd).
drift_add_gtest(daemon_telemetry_diagnostics_test SOURCES telemetry_diagnostics_test.cpp
                LIBS drift_daemon)
drift_add_gtest(daemon_dds_telemetry_bridge_test SOURCES dds_telemetry_bridge_test.cpp
                LIBS drift_daemon LABELS unit tsan)
target_compile_definitions(daemon_dds_telemetry_bridge_test PRIVATE
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
