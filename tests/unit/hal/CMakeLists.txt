# hal unit tests
add_subdirectory(can)
