# drift::policy (being written: trajectory source)
add_library(drift_policy INTERFACE)
add_library(drift::policy ALIAS drift_policy)
target_link_libraries(drift_policy INTERFACE drift::rt)
