# drift::record — MCAP recording of the executor (the project's own MCAP writer and reader), the
# recorder behind `recording:` / `driftctl record`, and driftd --replay (docs/recording.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)

add_library(drift_record
  mcap_writer.cpp
  mcap_reader.cpp
  record_status.cpp
  record_schema.cpp
  recorder.cpp
  truth_channel.cpp
  replay.cpp)
add_library(drift::record ALIAS drift_record)
target_link_libraries(drift_record PUBLIC drift::rt drift::base drift::config
                      PRIVATE nlohmann_json::nlohmann_json PkgConfig::ZSTD ZLIB::ZLIB)
drift_target_defaults(drift_record)
