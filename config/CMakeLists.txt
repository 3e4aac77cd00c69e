add_library(drift_config
  config.cpp
  yaml_node.cpp
  yaml_load.cpp
  hal_can.cpp
  hal_dds.cpp
  telemetry_dds.cpp
  hal_mujoco.cpp
  features.cpp
  policy_builtin.cpp
  cameras.cpp)
add_library(drift::config ALIAS drift_config)
target_include_directories(drift_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(drift_config PUBLIC drift::base yaml-cpp)
drift_target_defaults(drift_config)
