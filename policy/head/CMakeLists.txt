# drift::policy_head: safetensors reader, Eigen layers, the DrifOv head and the normalizer.
add_library(drift_policy_head STATIC
  strict_json.cpp
  safetensors.cpp
  head_config.cpp
  head_weights.cpp
  layers.cpp
  isa.cpp
  packed_gemm.cpp
  packed_gemm_avx2.cpp
  packed_gemm_avx512.cpp
  packed_gemm_avx512bf16.cpp
  pack_tokens_avx512.cpp
  vector_math_avx512.cpp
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
# - The build is baseline x86-64, so that one binary (the .deb) runs on any x86-64 CPU. The
#   compute-bound part, the packed GEMM of every linear layer, has AVX2+FMA and AVX-512
#   kernels chosen at run time (isa.hpp, DRIFT_ISA): they are functions with target
#   attributes in TUs that include no Eigen and no inline templates. Eigen itself must NOT be
#   compiled with different -m flags in different TUs of one binary: its templates would be
#   one symbol with several bodies and the linker keeps any of them (an AVX-512 body on a
#   baseline CPU is SIGILL). DRIFT_EIGEN_ARCH (default empty) compiles every Eigen TU of the
#   head for one -march, for a binary that never leaves the machine that built it.
# - Eigen is included as SYSTEM so its warnings stay out of ours.
set(DRIFT_EIGEN_ARCH "" CACHE STRING
    "-march for all Eigen code of the head and encoder (empty: baseline x86-64, portable)")
function(drift_head_eigen_settings tgt)
  target_link_libraries(${tgt} PRIVATE Eigen3::Eigen)
  target_compile_definitions(${tgt} PRIVATE EIGEN_STACK_ALLOCATION_LIMIT=4194304
                             EIGEN_DONT_PARALLELIZE)
  get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(${tgt} SYSTEM PRIVATE ${_eigen_inc})
  if(DRIFT_EIGEN_ARCH)
    target_compile_options(${tgt} PRIVATE -march=${DRIFT_EIGEN_ARCH})
  endif()
  # GCC 12 reports (maybe-)uninitialized inside its own avx512fintrin.h when Eigen's
  # AVX-512 kernels are inlined (_mm512_undefined_ps; GCC bug 105593): not our code.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${tgt} PRIVATE -Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
endfunction()
drift_head_eigen_settings(drift_policy_head)
drift_target_defaults(drift_policy_head)
