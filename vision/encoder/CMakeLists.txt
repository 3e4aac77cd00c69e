# drift::encoder: the built-in vision encoder (issue 8, policy.features: builtin). Reuses the
# head's safetensors reader, Eigen layers, packed GEMM and thread pool (drift::policy_head).
add_library(drift_encoder STATIC
  tokenizer.cpp
  encoder_config.cpp
  vision_encoder.cpp
  encoder_forward.cpp)
add_library(drift::encoder ALIAS drift_encoder)
target_include_directories(drift_encoder PUBLIC ${PROJECT_SOURCE_DIR})
# Eigen stays PRIVATE behind the pimpl, compiled with the head's settings (stack allocation
# limit, no OpenMP, one ISA for all Eigen code) so that every instantiation of Eigen's
# templates agrees. Its linear layers take the head's run-time dispatched packed GEMM.
target_link_libraries(drift_encoder PUBLIC drift::config drift::policy_head Threads::Threads)
drift_head_eigen_settings(drift_encoder)
drift_target_defaults(drift_encoder)
