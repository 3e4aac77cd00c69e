# drift::comms_dds — Cyclone DDS wrappers (participant, QoS, board, CRC), the IDL types and the
# DDS telemetry publisher.
find_package(CycloneDDS REQUIRED GLOBAL)
include(${CycloneDDS_DIR}/idlc/Generate.cmake)

# idlc output: generated C is compiled into its own library without drift's warning flags and
# its headers are SYSTEM includes for everything that links it.
idlc_generate(TARGET drift_dds_idl_gen
  FILES idl/ros2_msgs.idl idl/unitree_hg.idl idl/unitree_go.idl idl/drift_msgs.idl
        idl/drift_vision.idl
  DEFAULT_EXTENSIBILITY final)
add_library(drift_dds_idl STATIC)
add_library(drift::dds_idl ALIAS drift_dds_idl)
target_link_libraries(drift_dds_idl PRIVATE drift_dds_idl_gen PUBLIC CycloneDDS::ddsc)
target_include_directories(drift_dds_idl SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(drift_dds_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(drift_dds_idl PRIVATE -w)

add_library(drift_comms_dds crc32.cpp cyclone_threads.cpp qos.cpp participant.cpp telemetry_publisher.cpp
  vision_topics.cpp)
add_library(drift::comms_dds ALIAS drift_comms_dds)
target_include_directories(drift_comms_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(drift_comms_dds PUBLIC drift::base drift::config drift::dds_idl CycloneDDS::ddsc)
drift_target_defaults(drift_comms_dds)

# drift-ddsbackbone: the example remote backbone for `policy.features.source: dds` (and the
# test peer of tests/integration/vision_dds); its source lives with the other tools.
if(EXISTS ${PROJECT_SOURCE_DIR}/tools/dds_backbone/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tools/dds_backbone ${CMAKE_CURRENT_BINARY_DIR}/dds_backbone)
endif()
