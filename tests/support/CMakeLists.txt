# The allocation guard (alloc_guard.hpp) of every "allocates nothing" test. Its object holds
# both the guard and the replaced malloc/new, so a test that names the guard links both.
add_library(drift_test_alloc STATIC alloc_guard.cpp)
target_include_directories(drift_test_alloc PUBLIC ${PROJECT_SOURCE_DIR})
drift_target_defaults(drift_test_alloc)
