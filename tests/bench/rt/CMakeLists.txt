add_executable(drift_queue_bench queue_bench.cpp)
target_link_libraries(drift_queue_bench PRIVATE drift::rt drift::hal_sim benchmark::benchmark)
drift_target_defaults(drift_queue_bench)

add_executable(drift_jitter_bench jitter_bench.cpp)
target_link_libraries(drift_jitter_bench PRIVATE drift::rt drift::hal_sim drift::policy CLI11::CLI11)
drift_target_defaults(drift_jitter_bench)
