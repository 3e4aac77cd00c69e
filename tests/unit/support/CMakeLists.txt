# Self-tests of tests/support (the allocation guard every "allocates nothing" test relies on).
drift_add_gtest(support_alloc_guard_test SOURCES alloc_guard_test.cpp LIBS drift_test_alloc
                LABELS unit)
drift_add_gtest(support_float_compare_test SOURCES float_compare_test.cpp LABELS unit)
