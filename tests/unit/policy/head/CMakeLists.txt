# Unit tests of policy/head, and of the trained demo head it ships (models/sim-demo/). The parity goldens are generated here, during the build, by the
# PyTorch reference (tools/reference/make_goldens.py): nothing large is committed.
set(DRIFT_REFERENCE_PYTHON /usr/bin/python3 CACHE FILEPATH
    "Python with torch and numpy for the DrifOv reference (Debian: python3-torch)")
execute_process(COMMAND ${DRIFT_REFERENCE_PYTHON} -c "import torch, numpy"
                RESULT_VARIABLE _drift_torch_rc OUTPUT_QUIET ERROR_QUIET)

drift_add_gtest(policy_safetensors_test
  SOURCES safetensors_test.cpp
  LIBS drift::policy_head
  LABELS unit)
drift_add_gtest(policy_head_thread_pool_test
  SOURCES thread_pool_test.cpp
  LIBS drift::policy_head
  LABELS unit tsan)
drift_add_gtest(policy_strict_json_test
  SOURCES strict_json_test.cpp
  LIBS drift::policy_head
  LABELS unit)
drift_add_gtest(policy_normalizer_test
  SOURCES normalizer_test.cpp
  LIBS drift::policy_head
  LABELS unit)

# The packed FP32/BF16 kernels against exact products, on every kernel path.
drift_add_gtest(policy_packed_gemm_test
  SOURCES packed_gemm_test.cpp
  LIBS drift::policy_head
  LABELS unit ISA_PATHS)
drift_head_eigen_settings(policy_packed_gemm_test)

# The shipped head against the expected chunks the trainer recorded (no torch needed).
drift_add_gtest(train_trained_head_test
  SOURCES trained_head_test.cpp
  LIBS drift::policy_head
  LABELS unit ISA_PATHS)

if(NOT _drift_torch_rc EQUAL 0)
  message(WARNING "${DRIFT_REFERENCE_PYTHON} cannot import torch/numpy: the DrifOv parity and "
                  "allocation tests are not built (run scripts/install-deps.sh)")
  return()
endif()

set(_gold_dir ${CMAKE_CURRENT_BINARY_DIR}/head_goldens)
set(_ref ${PROJECT_SOURCE_DIR}/tools/reference)
add_custom_command(
  OUTPUT ${_gold_dir}/cases.txt
  COMMAND ${DRIFT_REFERENCE_PYTHON} ${_ref}/make_goldens.py --out ${_gold_dir}
  WORKING_DIRECTORY ${_ref}
  DEPENDS ${_ref}/make_goldens.py ${_ref}/drifov_reference.py ${_ref}/export_safetensors.py
          ${_ref}/normalizer_reference.py
  COMMENT "Generating DrifOv head goldens with the PyTorch reference"
  VERBATIM)
add_custom_target(policy_head_goldens DEPENDS ${_gold_dir}/cases.txt)

# The parity and allocation tests run on every kernel path (ISA_PATHS: isa_baseline.*,
# isa_avx2.*, isa_avx512.*), so that a CPU of any kind is covered by one of them.
drift_add_gtest(policy_head_parity_test
  SOURCES head_parity_test.cpp golden_case.cpp
  LIBS drift::policy_head
  LABELS unit ISA_PATHS)
drift_add_gtest(policy_head_alloc_test
  SOURCES head_alloc_test.cpp golden_case.cpp
  LIBS drift::policy_head drift_test_alloc
  LABELS unit ISA_PATHS)
foreach(t policy_head_parity_test policy_head_alloc_test)
  add_dependencies(${t} policy_head_goldens)
  target_compile_definitions(${t} PRIVATE DRIFT_HEAD_GOLDEN_DIR="${_gold_dir}")
endforeach()
