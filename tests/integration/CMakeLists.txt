# integration tests
add_subdirectory(daemon)
add_subdirectory(dds)
add_subdirectory(can)
add_subdirectory(worker)
add_subdirectory(python)
add_subdirectory(ops)
