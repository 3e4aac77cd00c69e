drift_add_gtest(comms_can_mit_codec_test SOURCES mit_codec_test.cpp LIBS drift::comms_can LABELS unit)
drift_add_gtest(comms_can_cia402_test SOURCES cia402_test.cpp LIBS drift::comms_can LABELS unit)
drift_add_gtest(comms_can_frame_test SOURCES frame_test.cpp LIBS drift::comms_can LABELS unit)
drift_add_gtest(comms_can_mock_bus_test SOURCES mock_bus_test.cpp LIBS drift::comms_can LABELS unit)
