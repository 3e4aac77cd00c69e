add_subdirectory(head)
# drift::policy — chunk sources that write the queue through rt's writer API: the trajectory
# player and the asynchronous inference worker (DrifOv head or scripted reference planner).
add_library(drift_policy
  source/chunk_source.cpp
  source/external_source.cpp
  source/trajectory_file.cpp
  source/trajectory_source.cpp
  source/mujoco_expert_source.cpp
  features/feature_config.cpp
  features/board_features.cpp
  features/mujoco_features.cpp
  worker/delay_estimator.cpp
  worker/sim_scene.cpp
  worker/planner.cpp
  worker/worker_core.cpp
  worker/queue_view.cpp
  worker/inference_worker.cpp)
add_library(drift::policy ALIAS drift_policy)
# board_features: the worker's FeatureProvider on the feature board that drift-vision or an
# external backbone writes; drift::boards and drift::config link no OpenCV.
target_link_libraries(drift_policy PUBLIC drift::base drift::rt drift::config drift::policy_head drift::boards
                      drift::mujoco_scene
                      nlohmann_json::nlohmann_json)
drift_target_defaults(drift_policy)

