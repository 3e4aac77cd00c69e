# integration tests
add_subdirectory(daemon)
add_subdirectory(dds)
add_subdirectory(can)
