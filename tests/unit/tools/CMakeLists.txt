# Tests of the reference trainer (tools/reference/train/).
add_test(NAME train_losses
         COMMAND /usr/bin/python3 -m unittest discover -s ${PROJECT_SOURCE_DIR}/tools/reference/train -p "test_*.py")
set_tests_properties(train_losses PROPERTIES LABELS unit TIMEOUT 300)
