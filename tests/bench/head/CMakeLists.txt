# Google Benchmark of the full-size DrifOv head and of the GEMM rate it is compared with.
# Weights are generated at bench time by run_head_bench.py (never committed).
add_executable(drift_head_bench head_bench.cpp)
target_link_libraries(drift_head_bench PRIVATE drift::policy_head benchmark::benchmark
                      Threads::Threads)
target_include_directories(drift_head_bench PRIVATE ${PROJECT_SOURCE_DIR})
drift_head_eigen_settings(drift_head_bench)  # its GEMM benchmark compiles Eigen code
drift_target_defaults(drift_head_bench)
