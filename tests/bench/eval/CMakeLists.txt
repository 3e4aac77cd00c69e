# drift_eval: the asynchronous-inference evaluation (issue 4) in simulated time. The episode
# runner, metrics, sweeps and Markdown report are a library shared with the test; the PNG plots
# (OpenCV) live in the executable only.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(drift_eval_core STATIC
  episode.cpp
  metrics.cpp
  sweeps.cpp
  report.cpp)
target_include_directories(drift_eval_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(drift_eval_core PUBLIC drift::policy drift::hal_sim drift::rt drift::config)
drift_target_defaults(drift_eval_core)

add_executable(drift_eval drift_eval_main.cpp plots.cpp)
target_include_directories(drift_eval SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(drift_eval PRIVATE drift_eval_core opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(drift_eval PRIVATE DRIFT_EVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              DRIFT_EVAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
drift_target_defaults(drift_eval)

drift_add_gtest(drift_eval_test SOURCES eval_test.cpp LIBS drift_eval_core LABELS unit)
