# drift::policy_head: safetensors reader, Eigen layers, the DrifOv head and the normalizer.
add_library(drift_policy_head STATIC
  json_value.cpp
  safetensors.cpp
  head_config.cpp
  head_weights.cpp
  layers.cpp
  normalizer.cpp
  thread_pool.cpp
  drifov_head.cpp
  head_forward.cpp)
add_library(drift::policy_head ALIAS drift_policy_head)
target_include_directories(drift_policy_head PUBLIC ${PROJECT_SOURCE_DIR})
# Eigen stays PRIVATE: the public header (drifov_head.hpp) hides it behind a pimpl, so no
# dependent compiles Eigen code with other flags (-march, allocation limit) than ours.
target_link_libraries(drift_policy_head PUBLIC drift::config Threads::Threads
                      PRIVATE Eigen3::Eigen)
# Eigen's GEMM packs its operand blocks with alloca below this limit and with malloc above
# it; 4 MiB keeps every product of the head on the stack (the workers have 16 MiB stacks),
# which is what makes a forward pass allocation-free. Our own threads split the work, so
# Eigen must not start OpenMP threads of its own.
target_compile_definitions(drift_policy_head PRIVATE EIGEN_STACK_ALLOCATION_LIMIT=4194304
                           EIGEN_DONT_PARALLELIZE)
# Eigen as SYSTEM so its warnings stay out of ours.
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(drift_policy_head SYSTEM PRIVATE ${_eigen_inc})
# The head is compute-bound GEMM: build it for the CPU it runs on (the robot PC builds its
# own daemon). Set DRIFT_HEAD_ARCH="" for a portable build.
set(DRIFT_HEAD_ARCH "native" CACHE STRING "-march for the DrifOv head (empty: compiler default)")
if(DRIFT_HEAD_ARCH)
  target_compile_options(drift_policy_head PRIVATE -march=${DRIFT_HEAD_ARCH})
endif()
drift_target_defaults(drift_policy_head)
# GCC 12 reports -Wmaybe-uninitialized inside its own avx512fintrin.h when Eigen's AVX-512
# kernels are inlined (_mm512_undefined_ps; GCC bug 105593). Not our code and not a real
# read of uninitialised memory.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(drift_policy_head PRIVATE -Wno-maybe-uninitialized)
endif()
