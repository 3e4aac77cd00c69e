# Camera capture + preprocessing per frame (issue 8); numbers in BENCHMARKS.md "Cameras".
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)
add_executable(drift_capture_bench capture_bench.cpp)
target_link_libraries(drift_capture_bench PRIVATE drift::sensors
                      benchmark::benchmark Threads::Threads)
drift_target_defaults(drift_capture_bench)
