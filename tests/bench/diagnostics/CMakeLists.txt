# The rate of driftd's DDS telemetry seen by a subscriber (BENCHMARKS.md, "DDS telemetry").
add_executable(telemetry_rate_bench telemetry_rate_bench.cpp)
target_link_libraries(telemetry_rate_bench PRIVATE drift_ops_test_support drift_test_ros2_reader_idl
                      CycloneDDS::ddsc)
target_include_directories(telemetry_rate_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(telemetry_rate_bench PRIVATE
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")
drift_target_defaults(telemetry_rate_bench)
add_dependencies(telemetry_rate_bench driftd)
