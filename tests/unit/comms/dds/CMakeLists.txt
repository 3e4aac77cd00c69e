# comms/dds unit tests. Anything touching DDS uses the loopback-only Cyclone config.
set(_dds_xml "DRIFT_DDS_LOOPBACK_XML=\"${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml\"")
drift_add_gtest(comms_dds_crc32_test SOURCES crc32_test.cpp LIBS drift::comms_dds LABELS unit)
drift_add_gtest(comms_dds_latest_board_test SOURCES latest_board_test.cpp LIBS drift::comms_dds
                LABELS unit tsan)
foreach(t qos_test telemetry_publisher_test cyclone_threads_test)
  drift_add_gtest(comms_dds_${t} SOURCES ${t}.cpp LIBS drift::comms_dds LABELS unit)
  target_compile_definitions(comms_dds_${t} PRIVATE ${_dds_xml})
endforeach()
