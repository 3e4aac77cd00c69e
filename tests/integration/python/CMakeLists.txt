# The pure-Python queue client (tools/drift_shm.py) against a running driftd.
add_test(NAME python_external_writer
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_external_writer.py
                 $<TARGET_FILE:driftd> ${PROJECT_SOURCE_DIR})
set_tests_properties(python_external_writer PROPERTIES ENVIRONMENT
                     DRIFT_SHM_ATOMICS=$<TARGET_FILE:drift_shm_atomics>)
set_tests_properties(python_external_writer PROPERTIES LABELS integration TIMEOUT 120)
# A writer written from docs/queue.md alone loses its lease and is refused.
add_test(NAME python_docs_writer
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_docs_writer.py
                 $<TARGET_FILE:driftd> ${PROJECT_SOURCE_DIR} $<TARGET_FILE:drift_shm_atomics>)
set_tests_properties(python_docs_writer PROPERTIES LABELS integration TIMEOUT 120)
