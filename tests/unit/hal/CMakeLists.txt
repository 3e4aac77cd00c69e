# hal unit tests
add_subdirectory(sim)
add_subdirectory(can)
add_subdirectory(dds)
add_subdirectory(mujoco)
