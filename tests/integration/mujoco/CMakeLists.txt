# driftd end to end on the MuJoCo scene with the scripted expert (headless: EGL surfaceless),
# two seeds at twice real time; tests/mujoco_seeds.sh runs the ten-seed acceptance by hand.
add_test(NAME mujoco_driftd_expert_two_seeds
         COMMAND ${PROJECT_SOURCE_DIR}/tests/mujoco_seeds.sh 2 8 --sim-speed 2)
set_tests_properties(mujoco_driftd_expert_two_seeds PROPERTIES
                     LABELS integration ENVIRONMENT "DRIFTD=${PROJECT_BINARY_DIR}/daemon/driftd"
                     TIMEOUT 120)
# --stop-on-success and --sim-duration through a real driftd (the expert, --sim-speed max).
add_test(NAME mujoco_driftd_stop_conditions
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_stop_conditions.py)
set_tests_properties(mujoco_driftd_stop_conditions PROPERTIES
                     LABELS integration ENVIRONMENT "DRIFTD=${PROJECT_BINARY_DIR}/daemon/driftd"
                     TIMEOUT 180)
# tools/research/eval_mujoco.py: its metrics on a constructed MCAP with known seams, and a tiny
# grid end to end (two cells, one episode each, an untrained head) through real driftd processes.
add_test(NAME mujoco_eval_harness
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/research/test_eval_mujoco.py)
set_tests_properties(mujoco_eval_harness PROPERTIES
                     LABELS integration ENVIRONMENT "DRIFTD=${PROJECT_BINARY_DIR}/daemon/driftd"
                     TIMEOUT 300)
# tools/research/record_demos.py with two seeds: the /drift/truth channel and the HDF5 export.
add_test(NAME mujoco_record_demos_two_seeds
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_record_demos.py
                 $<TARGET_FILE:driftd> ${PROJECT_SOURCE_DIR})
set_tests_properties(mujoco_record_demos_two_seeds PROPERTIES LABELS integration TIMEOUT 180)
