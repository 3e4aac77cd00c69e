# drift::rt — shm segment, chunk queue, state board, executor, RT loop. Knows no transport and
# no model: it drives the abstract RobotHal (hal/robot_hal.hpp).
add_library(drift_rt
  shm_segment.cpp
  chunk_queue.cpp
  safety_filter.cpp
  executor.cpp
  rt_loop.cpp
  telemetry.cpp
  hal_counter_export.cpp
  log_ring.cpp)
add_library(drift::rt ALIAS drift_rt)
target_link_libraries(drift_rt PUBLIC drift::base drift::hal_api drift::config Threads::Threads rt)
drift_target_defaults(drift_rt)
# The RT-path loops (row copy + finiteness check, interpolation) are meant to vectorise.
target_compile_options(drift_rt PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
