# The pure-Python queue client (tools/drift_shm.py) against a running driftd.
add_test(NAME python_external_writer
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_external_writer.py
                 $<TARGET_FILE:driftd> ${PROJECT_SOURCE_DIR})
set_tests_properties(python_external_writer PROPERTIES LABELS integration TIMEOUT 120)
