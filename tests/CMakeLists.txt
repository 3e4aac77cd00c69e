include(GoogleTest)

# drift_add_gtest(<name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>])
# One executable per unit; tests are discovered into CTest with the given labels
# ("unit", "stress", "integration", "slow"). The TSan job runs the label "tsan".
function(drift_add_gtest name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main Threads::Threads)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  drift_target_defaults(${name})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  # The paths are also compiled in (tests/support/test_config.hpp) so that a test binary run by
  # hand finds them; the environment variables win when set.
  target_compile_definitions(${name} PRIVATE DRIFT_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             DRIFT_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # gtest_discover_tests forwards PROPERTIES as one list: escape the list separators.
  string(REPLACE ";" "\\;" T_LABELS_ESC "${T_LABELS}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${T_LABELS_ESC}"
               ENVIRONMENT "DRIFT_SOURCE_DIR=${PROJECT_SOURCE_DIR}\\;DRIFT_BINARY_DIR=${PROJECT_BINARY_DIR}")
endfunction()

add_subdirectory(support)
add_subdirectory(unit)
add_subdirectory(integration)
if(DRIFT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
