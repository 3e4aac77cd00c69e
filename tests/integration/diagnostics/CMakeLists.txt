# /diagnostics and the other DDS telemetry topics of a real driftd, read by a subscriber built
# from its own IDL (ros2_reader_msgs.idl, written from the standard ROS 2 .msg definitions),
# not from driftd's comms/dds/idl: the test binary links Cyclone DDS and that IDL only.
idlc_generate(TARGET drift_test_ros2_reader_idl_gen FILES ros2_reader_msgs.idl
              DEFAULT_EXTENSIBILITY final)
add_library(drift_test_ros2_reader_idl STATIC)
target_link_libraries(drift_test_ros2_reader_idl PRIVATE drift_test_ros2_reader_idl_gen
                      PUBLIC CycloneDDS::ddsc)
target_include_directories(drift_test_ros2_reader_idl SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_compile_options(drift_test_ros2_reader_idl PRIVATE -w)
drift_add_gtest(integration_diagnostics_test SOURCES diagnostics_test.cpp
                LIBS drift_ops_test_support drift_test_ros2_reader_idl CycloneDDS::ddsc
                LABELS integration)
target_compile_definitions(integration_diagnostics_test PRIVATE
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
add_dependencies(integration_diagnostics_test driftd driftctl)

drift_add_gtest(integration_log_timestamps_test SOURCES log_timestamps_test.cpp
                LIBS drift_ops_test_support LABELS integration)
add_dependencies(integration_log_timestamps_test driftd)

drift_add_gtest(integration_can_diagnostics_test SOURCES can_diagnostics_test.cpp
                LIBS drift_ops_test_support drift_test_ros2_reader_idl CycloneDDS::ddsc
                LABELS integration)
target_compile_definitions(integration_can_diagnostics_test PRIVATE
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
add_dependencies(integration_can_diagnostics_test driftd drift-canmotors)
