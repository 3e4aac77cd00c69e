# drift::rt (being written: shm segment, chunk queue, state board, executor)
add_library(drift_rt INTERFACE)
add_library(drift::rt ALIAS drift_rt)
target_link_libraries(drift_rt INTERFACE drift::hal_api)
