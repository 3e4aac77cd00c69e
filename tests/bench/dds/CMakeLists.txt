# Round-trip benchmark tool (run with run_dds_bench.sh, next to ddsperf ping/pong).
add_executable(drift_dds_rtt_bench dds_round_trip_bench.cpp)
target_link_libraries(drift_dds_rtt_bench PRIVATE drift::hal_dds drift_test_alloc)
drift_target_defaults(drift_dds_rtt_bench)
