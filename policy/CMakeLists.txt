add_subdirectory(head)
# Vision parts (issue 8), each its own target: cameras, shm boards, built-in encoder.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sensors/CMakeLists.txt)
  add_subdirectory(sensors)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/boards/CMakeLists.txt)
  add_subdirectory(boards)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/encoder/CMakeLists.txt)
  add_subdirectory(encoder)
endif()
# drift::policy — chunk sources that write the queue through rt's writer API: the trajectory
# player and the asynchronous inference worker (DrifOv head or scripted reference planner).
add_library(drift_policy
  source/chunk_source.cpp
  source/external_source.cpp
  source/trajectory_file.cpp
  source/trajectory_source.cpp
  features/feature_config.cpp
  worker/delay_estimator.cpp
  worker/worker_config.cpp
  worker/sim_scene.cpp
  worker/planner.cpp
  worker/worker_core.cpp
  worker/inference_worker.cpp)
add_library(drift::policy ALIAS drift_policy)
target_link_libraries(drift_policy PUBLIC drift::rt drift::config drift::policy_head
                      nlohmann_json::nlohmann_json)
drift_target_defaults(drift_policy)

# drift::vision — the daemon's vision side (docs/vision.md): cameras → observation board →
# backbone (built-in encoder, external process, DDS bridge) → feature board → the worker.
add_library(drift_vision
  features/observation_writer.cpp
  features/builtin_source.cpp
  features/vision_pipeline.cpp)
add_library(drift::vision ALIAS drift_vision)
target_link_libraries(drift_vision PUBLIC drift::policy drift::sensors drift::boards drift::encoder
                      drift::rt)
drift_target_defaults(drift_vision)
