include(GoogleTest)

# drift_add_gtest(<name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>])
# One executable per unit; tests are discovered into CTest with the given labels
# ("unit", "stress", "integration", "slow"). The TSan job (scripts/test.sh) runs the queue, state board and executor binaries.
function(drift_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main Threads::Threads)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  drift_target_defaults(${name})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  # The source and build paths are compiled in (tests/support/test_config.hpp); environment
  # variables DRIFT_SOURCE_DIR / DRIFT_BINARY_DIR override them for a binary run elsewhere.
  # (gtest_discover_tests flattens PROPERTIES into one list, so list-valued properties such
  # as several labels or environment entries cannot be passed through it reliably: the first
  # label is the CTest label, the others are documentation.)
  target_compile_definitions(${name} PRIVATE DRIFT_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             DRIFT_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")
  list(GET T_LABELS 0 T_LABEL)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABEL}")
endfunction()

add_subdirectory(support)
add_subdirectory(unit)
add_subdirectory(integration)
if(DRIFT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
