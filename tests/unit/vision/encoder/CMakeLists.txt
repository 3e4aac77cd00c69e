# Unit tests of vision/encoder. The goldens and the demo encoder are committed
# (tools/reference/goldens/vision_encoder/, models/vision-demo/), so the C++ tests need no
# Python; the Python-side tests run only where torch is importable.
set(_enc_test_libs drift::encoder drift::policy_head)
drift_add_gtest(encoder_tokenizer_test
  SOURCES tokenizer_test.cpp encoder_test_util.cpp
  LIBS ${_enc_test_libs}
  LABELS unit)
drift_add_gtest(encoder_parity_test
  SOURCES encoder_parity_test.cpp encoder_test_util.cpp
  LIBS ${_enc_test_libs}
  LABELS unit ISA_PATHS)
drift_add_gtest(encoder_load_test
  SOURCES encoder_load_test.cpp encoder_test_util.cpp
  LIBS ${_enc_test_libs}
  LABELS unit)
drift_add_gtest(encoder_input_test
  SOURCES encoder_input_test.cpp encoder_test_util.cpp
  LIBS ${_enc_test_libs}
  LABELS unit)
drift_add_gtest(encoder_alloc_test
  SOURCES encoder_alloc_test.cpp encoder_test_util.cpp
  LIBS ${_enc_test_libs} drift_test_alloc
  LABELS unit ISA_PATHS)
drift_add_gtest(encoder_head_test
  SOURCES encoder_head_test.cpp encoder_test_util.cpp
  LIBS ${_enc_test_libs}
  LABELS unit)
add_custom_target(encoder_tests DEPENDS encoder_tokenizer_test encoder_parity_test
                  encoder_load_test encoder_input_test encoder_alloc_test encoder_head_test)

if(NOT DEFINED DRIFT_REFERENCE_PYTHON)
  set(DRIFT_REFERENCE_PYTHON /usr/bin/python3)
endif()
execute_process(COMMAND ${DRIFT_REFERENCE_PYTHON} -c "import torch, numpy"
                RESULT_VARIABLE _enc_torch_rc OUTPUT_QUIET ERROR_QUIET)
if(_enc_torch_rc EQUAL 0)
  set(_ref ${PROJECT_SOURCE_DIR}/tools/reference)
  # The reference module's own tests (tokenizer cases shared with the C++ test, conv
  # equivalence of the patch embedding, metadata round trip).
  add_test(NAME encoder_reference_python
           COMMAND ${DRIFT_REFERENCE_PYTHON} ${_ref}/vision_encoder_test.py
           WORKING_DIRECTORY ${_ref})
  # Regenerates the demo encoder and the goldens into a temp dir and compares them with the
  # committed files (weights byte for byte).
  add_test(NAME encoder_demo_reproducible
           COMMAND ${DRIFT_REFERENCE_PYTHON} ${_ref}/make_demo_encoder.py --check
           WORKING_DIRECTORY ${_ref})
  set_tests_properties(encoder_reference_python encoder_demo_reproducible
                       PROPERTIES LABELS unit TIMEOUT 120)
else()
  message(WARNING "${DRIFT_REFERENCE_PYTHON} cannot import torch/numpy: the encoder's Python "
                  "reference tests are not registered")
endif()
