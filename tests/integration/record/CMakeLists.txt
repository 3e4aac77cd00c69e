# Recording end to end (driftd, driftctl record, @mcap/core in Node, driftd --replay, the HDF5
# converter). Skipped (77) without node; scripts/install-deps.sh installs @mcap/core into
# tests/integration/record/node.
add_test(NAME record_end_to_end
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_recording.py
                 $<TARGET_FILE:driftd> $<TARGET_FILE:driftctl> ${PROJECT_SOURCE_DIR})
set_tests_properties(record_end_to_end PROPERTIES LABELS integration TIMEOUT 180
                     SKIP_RETURN_CODE 77)

# Camera frames (JPEG), chunk provenance and a mid-run episode's bit-identical replay, with
# driftd and drift-vision on config/sim-camera.yaml.
add_test(NAME record_cameras
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_recording_cameras.py
                 $<TARGET_FILE:driftd> $<TARGET_FILE:driftctl> $<TARGET_FILE:drift-vision>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(record_cameras PROPERTIES LABELS integration TIMEOUT 240
                     SKIP_RETURN_CODE 77)
