add_subdirectory(config)
add_subdirectory(rt)
add_subdirectory(hal)
add_subdirectory(policy)
