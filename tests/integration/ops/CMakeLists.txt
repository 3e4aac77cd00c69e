# Operations tests: real driftd/driftctl processes (notify protocol, signals, shm permissions,
# driftctl commands) and the install/packaging path. They need the driftd and driftctl
# executables of this build tree.
add_library(drift_ops_test_support STATIC ops_support.cpp)
target_link_libraries(drift_ops_test_support PUBLIC drift::rt)
target_include_directories(drift_ops_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(drift_ops_test_support PRIVATE
  DRIFT_OPS_BINARY_DIR="${PROJECT_BINARY_DIR}" DRIFT_OPS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
drift_target_defaults(drift_ops_test_support)

foreach(t notify driftctl signals signal_burst shm_permissions install)
  drift_add_gtest(ops_${t}_test SOURCES ${t}_test.cpp LIBS drift_ops_test_support
                  LABELS integration)
  add_dependencies(ops_${t}_test driftd driftctl)
endforeach()
add_dependencies(ops_install_test drift-vision)

# A library whose constructor starts a thread before driftd's main() (signal_burst_test).
add_library(drift_early_thread_preload MODULE early_thread_preload.cpp)
target_link_libraries(drift_early_thread_preload PRIVATE Threads::Threads)
drift_target_defaults(drift_early_thread_preload)
add_dependencies(ops_signal_burst_test drift_early_thread_preload)
target_compile_definitions(ops_signal_burst_test PRIVATE
  DRIFT_EARLY_THREAD_PRELOAD="$<TARGET_FILE:drift_early_thread_preload>")

target_compile_definitions(ops_install_test PRIVATE DRIFT_OPS_CMAKE="${CMAKE_COMMAND}"
                                                   DRIFT_OPS_CPACK="${CMAKE_CPACK_COMMAND}")
