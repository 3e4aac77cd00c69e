# drift::record — MCAP recording of the executor (the project's own MCAP writer and reader), the
# recorder behind `recording:` / `driftctl record`, and driftd --replay (docs/recording.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)
# JPEG encoding of the observation board's frames (record/camera_recorder.hpp): libjpeg, not
# OpenCV (whose static initialisers start threads before driftd's main()).
find_package(JPEG REQUIRED)

add_library(drift_record
  mcap_writer.cpp
  mcap_reader.cpp
  record_status.cpp
  record_schema.cpp
  recorder.cpp
  camera_recorder.cpp
  truth_channel.cpp
  replay.cpp)
add_library(drift::record ALIAS drift_record)
target_link_libraries(drift_record PUBLIC drift::rt drift::base drift::config drift::boards
                      PRIVATE nlohmann_json::nlohmann_json PkgConfig::ZSTD ZLIB::ZLIB JPEG::JPEG)
drift_target_defaults(drift_record)
