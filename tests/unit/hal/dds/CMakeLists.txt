# DDS HAL tests: real Cyclone DDS, loopback only (tests/dds/cyclonedds-loopback.xml).
set(_dds_xml "DRIFT_DDS_LOOPBACK_XML=\"${PROJECT_SOURCE_DIR}/tests/dds/cyclonedds-loopback.xml\"")
foreach(t dds_hal_config_test joint_mapping_test dds_hal_test dds_bad_input_test)
  drift_add_gtest(hal_${t} SOURCES ${t}.cpp LIBS drift::hal_dds drift::dds_peer LABELS unit)
  target_compile_definitions(hal_${t} PRIVATE ${_dds_xml} DRIFT_DDS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
drift_add_gtest(hal_dds_hal_alloc_test SOURCES dds_hal_alloc_test.cpp
                LIBS drift::hal_dds drift::dds_peer drift_test_alloc LABELS unit)
target_compile_definitions(hal_dds_hal_alloc_test PRIVATE ${_dds_xml})
