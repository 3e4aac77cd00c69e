add_subdirectory(head)
# drift::policy — chunk sources that write the queue through rt's writer API: the trajectory
# player and the asynchronous inference worker (DrifOv head or scripted reference planner).
add_library(drift_policy
  source/trajectory_file.cpp
  source/trajectory_source.cpp
  worker/delay_estimator.cpp
  worker/worker_config.cpp
  worker/sim_scene.cpp
  worker/planner.cpp
  worker/worker_core.cpp
  worker/inference_worker.cpp)
add_library(drift::policy ALIAS drift_policy)
target_link_libraries(drift_policy PUBLIC drift::rt drift::config drift::policy_head)
drift_target_defaults(drift_policy)
