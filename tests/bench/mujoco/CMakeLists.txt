add_executable(drift_mujoco_bench mujoco_bench.cpp)
target_link_libraries(drift_mujoco_bench PRIVATE drift::hal_mujoco CLI11::CLI11)
drift_target_defaults(drift_mujoco_bench)
