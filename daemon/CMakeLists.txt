add_library(drift_daemon app.cpp)
target_link_libraries(drift_daemon PUBLIC drift::hal drift::policy drift::rt)
drift_target_defaults(drift_daemon)

add_executable(driftd driftd_main.cpp)
target_link_libraries(driftd PRIVATE drift_daemon)
drift_target_defaults(driftd)
