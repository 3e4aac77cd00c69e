# Google Benchmark of the built-in vision encoder on the committed demo weights. The
# side-by-side PyTorch timing is run by run_encoder_bench.py.
add_executable(drift_encoder_bench encoder_bench.cpp)
target_link_libraries(drift_encoder_bench PRIVATE drift::encoder benchmark::benchmark
                      Threads::Threads)
target_include_directories(drift_encoder_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(drift_encoder_bench PRIVATE
  DRIFT_ENCODER_BENCH_DEFAULT_MODEL="${PROJECT_SOURCE_DIR}/models/vision-demo/encoder.safetensors")
drift_target_defaults(drift_encoder_bench)
