# daemon/ unit tests (the parts that need no running driftd).
drift_add_gtest(daemon_telemetry_diagnostics_test SOURCES telemetry_diagnostics_test.cpp
                LIBS drift_daemon)
