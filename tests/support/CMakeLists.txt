# Allocation counting for the "RT path allocates nothing" tests.
add_library(drift_test_alloc STATIC alloc_counter.cpp)
target_include_directories(drift_test_alloc PUBLIC ${PROJECT_SOURCE_DIR})
drift_target_defaults(drift_test_alloc)
