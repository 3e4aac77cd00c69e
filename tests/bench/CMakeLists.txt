find_package(benchmark REQUIRED)
add_subdirectory(head)
add_subdirectory(rt)
add_subdirectory(dds)
