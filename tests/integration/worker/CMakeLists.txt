# The asynchronous worker as driftd runs it: a real daemon process with the DrifOv head (an
# untrained head generated here by the PyTorch reference, sized for config/sim.yaml) and an
# injected inference latency.
set(_demo ${CMAKE_CURRENT_BINARY_DIR}/demo_model)
set(_ref ${PROJECT_SOURCE_DIR}/tools/reference)
execute_process(COMMAND /usr/bin/python3 -c "import torch, numpy, yaml"
                RESULT_VARIABLE _drift_demo_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _drift_demo_rc EQUAL 0)
  message(WARNING "/usr/bin/python3 cannot import torch/numpy/yaml: the driftd worker test is "
                  "not built (run scripts/install-deps.sh)")
  return()
endif()
add_custom_command(
  OUTPUT ${_demo}/head.safetensors ${_demo}/stats.json
  COMMAND /usr/bin/python3 ${_ref}/make_demo_model.py --config ${PROJECT_SOURCE_DIR}/config/sim.yaml
          --out ${_demo}
  WORKING_DIRECTORY ${_ref}
  DEPENDS ${_ref}/make_demo_model.py ${_ref}/drifov_reference.py ${_ref}/export_safetensors.py
          ${PROJECT_SOURCE_DIR}/config/sim.yaml
  COMMENT "Generating an untrained DrifOv head for the worker integration test"
  VERBATIM)
add_custom_target(drift_demo_model DEPENDS ${_demo}/head.safetensors)
drift_add_gtest(driftd_worker_test SOURCES driftd_worker_test.cpp LIBS drift::rt LABELS integration)
add_dependencies(driftd_worker_test driftd driftctl drift_demo_model)
target_compile_definitions(driftd_worker_test PRIVATE DRIFT_DEMO_MODEL_DIR="${_demo}")
