# drift::sensors unit tests (issue 8, docs/cameras.md). The capture tests write real MJPG/AVI
# files with cv::VideoWriter into a temporary folder.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
drift_add_gtest(sensors_config_test SOURCES camera_config_test.cpp LIBS drift::sensors)
drift_add_gtest(sensors_preprocess_test SOURCES preprocess_test.cpp LIBS drift::sensors
                drift_test_alloc)
drift_add_gtest(sensors_pattern_test SOURCES pattern_test.cpp LIBS drift::sensors
                opencv_imgcodecs)
drift_add_gtest(sensors_capture_test SOURCES capture_test.cpp LIBS drift::sensors)
drift_add_gtest(sensors_backends_test SOURCES backends_test.cpp LIBS drift::sensors)
