add_executable(drift_record_bench record_bench.cpp)
target_link_libraries(drift_record_bench PRIVATE drift::record drift::hal_sim benchmark::benchmark)
drift_target_defaults(drift_record_bench)
