# Tests of the reference trainer (tools/reference/train/) and of the trained demo head it
# ships (models/sim-demo/).
add_test(NAME train_losses
         COMMAND /usr/bin/python3 -m unittest discover -s ${PROJECT_SOURCE_DIR}/tools/reference/train -p "test_*.py")
set_tests_properties(train_losses PROPERTIES LABELS unit TIMEOUT 300)

drift_add_gtest(train_trained_head_test
  SOURCES trained_head_test.cpp
  LIBS drift::policy_head
  LABELS unit)
