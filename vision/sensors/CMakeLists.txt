# drift::sensors — camera capture (drift-vision only): frame sources (OpenCV VideoCapture and a
# synthetic pattern), preprocessing, one capture thread per camera (docs/cameras.md).
find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)
add_library(drift_sensors
  preprocess.cpp
  pattern_source.cpp
  opencv_source.cpp
  camera.cpp)
add_library(drift::sensors ALIAS drift_sensors)
target_include_directories(drift_sensors PUBLIC ${PROJECT_SOURCE_DIR})
# OpenCV's headers are SYSTEM: their C++20 deprecation warnings are not ours.
target_include_directories(drift_sensors SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(drift_sensors PUBLIC drift::base drift::config opencv_core opencv_imgproc
                      opencv_videoio Threads::Threads)
drift_target_defaults(drift_sensors)
