# drift::policy_head: safetensors reader, Eigen layers, the DrifOv head and the normalizer.
add_library(drift_policy_head STATIC
  strict_json.cpp
  safetensors.cpp
  head_config.cpp
  head_weights.cpp
  layers.cpp
  packed_gemm.cpp
  normalizer.cpp
  thread_pool.cpp
  drifov_head.cpp
  head_forward.cpp)
add_library(drift::policy_head ALIAS drift_policy_head)
target_include_directories(drift_policy_head PUBLIC ${PROJECT_SOURCE_DIR})
# Eigen stays PRIVATE: the public header (drifov_head.hpp) hides it behind a pimpl, so no
# dependent compiles Eigen code with other flags (-march, allocation limit) than ours.
target_link_libraries(drift_policy_head PUBLIC drift::config Threads::Threads nlohmann_json::nlohmann_json)
# Eigen settings shared by every target that compiles Eigen code of the head (the library
# and tests/bench/head), so that all instantiations of Eigen templates agree:
# - Eigen's GEMM packs its operand blocks with alloca below EIGEN_STACK_ALLOCATION_LIMIT
#   and with malloc above it; 4 MiB keeps every product of the head on the stack (the
#   workers have 16 MiB stacks), which is what makes a forward pass allocation-free.
# - Our own pinned threads split the work, so Eigen must not start OpenMP threads.
# - The head is compute-bound GEMM: it is built for the CPU it runs on (the robot PC builds
#   its own daemon). Set DRIFT_HEAD_ARCH="" for a portable build.
# - Eigen is included as SYSTEM so its warnings stay out of ours.
set(DRIFT_HEAD_ARCH "native" CACHE STRING "-march for the DrifOv head (empty: compiler default)")
function(drift_head_eigen_settings tgt)
  target_link_libraries(${tgt} PRIVATE Eigen3::Eigen)
  target_compile_definitions(${tgt} PRIVATE EIGEN_STACK_ALLOCATION_LIMIT=4194304
                             EIGEN_DONT_PARALLELIZE)
  get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(${tgt} SYSTEM PRIVATE ${_eigen_inc})
  if(DRIFT_HEAD_ARCH)
    target_compile_options(${tgt} PRIVATE -march=${DRIFT_HEAD_ARCH})
  endif()
  # GCC 12 reports (maybe-)uninitialized inside its own avx512fintrin.h when Eigen's
  # AVX-512 kernels are inlined (_mm512_undefined_ps; GCC bug 105593): not our code.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${tgt} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
endfunction()
drift_head_eigen_settings(drift_policy_head)
drift_target_defaults(drift_policy_head)
