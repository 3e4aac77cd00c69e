# integration tests
add_subdirectory(daemon)
