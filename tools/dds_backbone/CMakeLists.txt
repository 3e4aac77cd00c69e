# drift-ddsbackbone: a stand-in remote vision backbone over DDS (docs/dds.md "Features over DDS").
add_executable(drift-ddsbackbone main.cpp backbone_features.cpp)
target_link_libraries(drift-ddsbackbone PRIVATE drift::base drift::comms_dds Threads::Threads)
drift_target_defaults(drift-ddsbackbone)
install(TARGETS drift-ddsbackbone RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
