# Self-tests of tests/support (the allocation guard every "allocates nothing" test relies on).
drift_add_gtest(support_alloc_guard_test SOURCES alloc_guard_test.cpp LIBS drift_test_alloc
                LABELS unit)
