# driftd and drift-vision as real processes: a real encoded video through the built-in encoder
# and the trained head; camera faults; another process as the backbone (C++ and Python
# clients); drift-vision killed and restarted while driftd runs.
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)
drift_add_gtest(driftd_vision_test SOURCES driftd_vision_test.cpp
                LIBS drift::boards drift::policy_head drift::rt opencv_core opencv_imgproc opencv_videoio
                LABELS integration)
target_include_directories(driftd_vision_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
add_dependencies(driftd_vision_test driftd drift-vision drift-ddsbackbone)
target_compile_definitions(
  driftd_vision_test PRIVATE
  DRIFT_DDS_BACKBONE="$<TARGET_FILE:drift-ddsbackbone>"
  DRIFT_DDS_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml")

add_test(NAME python_backbone
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_python_backbone.py
                 $<TARGET_FILE:driftd> ${PROJECT_SOURCE_DIR} $<TARGET_FILE:drift-vision>)
set_tests_properties(python_backbone PROPERTIES LABELS integration TIMEOUT 180)
