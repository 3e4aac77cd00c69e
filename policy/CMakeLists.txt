add_subdirectory(head)
# drift::policy — chunk sources that write the queue through rt's writer API.
add_library(drift_policy
  source/trajectory_file.cpp
  source/trajectory_source.cpp)
add_library(drift::policy ALIAS drift_policy)
target_link_libraries(drift_policy PUBLIC drift::rt drift::config)
drift_target_defaults(drift_policy)
