# SpscRing (rt/spsc_ring.hpp): unit tests and a two-thread stress test.
drift_add_gtest(rt_spsc_ring_test SOURCES ../spsc_ring_test.cpp LIBS Threads::Threads LABELS unit)
