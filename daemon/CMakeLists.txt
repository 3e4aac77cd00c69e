find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# OpenCV only for driftctl's plots: driftd links no camera or video library (vision/).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_library(drift_daemon
  app.cpp
  config_check.cpp
  wiring.cpp
  supervisor.cpp
  report_writer.cpp
  signal_guard.cpp
  config_reload.cpp
  dds_telemetry_bridge.cpp
  diagnostics.cpp
  log_sink.cpp
  notifier.cpp)
target_link_libraries(drift_daemon PUBLIC drift::hal drift::hal_dds drift::policy drift::rt drift::record
                      nlohmann_json::nlohmann_json PRIVATE PkgConfig::SYSTEMD)
drift_target_defaults(drift_daemon)

add_executable(driftd driftd_main.cpp)
target_link_libraries(driftd PRIVATE drift_daemon CLI11::CLI11)
drift_target_defaults(driftd)

# driftctl: observer and operator tool; reads the shm segment (read-only except estop/reset).
add_executable(driftctl
  driftctl_main.cpp
  driftctl_commands.cpp
  driftctl_plot.cpp
  driftctl_record.cpp)
target_include_directories(driftctl SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(driftctl PRIVATE drift::base drift::rt drift::config drift::record CLI11::CLI11 opencv_core opencv_imgproc
                      opencv_imgcodecs)
drift_target_defaults(driftctl)
