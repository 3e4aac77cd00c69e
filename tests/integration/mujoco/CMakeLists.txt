# driftd end to end on the MuJoCo scene with the scripted expert (headless: EGL surfaceless),
# two seeds at twice real time; tests/mujoco_seeds.sh runs the ten-seed acceptance by hand.
add_test(NAME mujoco_driftd_expert_two_seeds
         COMMAND ${PROJECT_SOURCE_DIR}/tests/mujoco_seeds.sh 2 8 --sim-speed 2)
set_tests_properties(mujoco_driftd_expert_two_seeds PROPERTIES
                     LABELS integration ENVIRONMENT "DRIFTD=${PROJECT_BINARY_DIR}/daemon/driftd"
                     TIMEOUT 120)
# tools/research/record_demos.py with two seeds: the /drift/truth channel and the HDF5 export.
add_test(NAME mujoco_record_demos_two_seeds
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_record_demos.py
                 $<TARGET_FILE:driftd> ${PROJECT_SOURCE_DIR})
set_tests_properties(mujoco_record_demos_two_seeds PROPERTIES LABELS integration TIMEOUT 180)
