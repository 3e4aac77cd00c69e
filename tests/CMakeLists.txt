include(GoogleTest)

# drift_add_gtest(<name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>] [ISA_PATHS])
# One executable per unit; its tests are discovered into CTest with every given label
# ("unit", "stress", "integration", "slow", "tsan"; default "unit").
# - "tsan": the test exercises a lock-free or concurrent type; scripts/test.sh builds the
#   targets listed in the global property DRIFT_TSAN_TARGETS (the target `tsan_tests`) in a
#   ThreadSanitizer tree and runs `ctest -L tsan` there. The label is the only list.
# - ISA_PATHS: the tests are registered once per kernel path of policy/head (isa.hpp), as
#   isa_baseline.*, isa_avx2.*, isa_avx512.* and isa_avx512_bf16.* with DRIFT_ISA set
#   accordingly (a path the CPU lacks falls back to the best it has, see isa.hpp).
function(drift_add_gtest name)
  cmake_parse_arguments(T "ISA_PATHS" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main Threads::Threads)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  drift_target_defaults(${name})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  # The source and build paths are compiled in (tests/support/test_config.hpp); environment
  # variables DRIFT_SOURCE_DIR / DRIFT_BINARY_DIR override them for a binary run elsewhere.
  target_compile_definitions(${name} PRIVATE DRIFT_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             DRIFT_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(T_ISA_PATHS)
    foreach(isa baseline avx2 avx512 avx512_bf16)
      _drift_discover(${name} "${T_LABELS}" "DRIFT_ISA=${isa}" isa_${isa}.)
    endforeach()
  else()
    _drift_discover(${name} "${T_LABELS}" "" "")
  endif()
  if("tsan" IN_LIST T_LABELS)
    set_property(GLOBAL APPEND PROPERTY DRIFT_TSAN_TARGETS ${name})
  endif()
endfunction()

# gtest_discover_tests flattens PROPERTIES into one list, so a list-valued property (two
# labels) cannot pass through it. Instead the discovered names go to a TEST_LIST variable
# and a CTest include file, read after gtest's own (TEST_INCLUDE_FILES keeps the order),
# sets the properties on exactly those tests. Check with `ctest -N -L tsan`.
function(_drift_discover name labels env prefix)
  string(MAKE_C_IDENTIFIER "${name}_${prefix}tests" list)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${prefix}" TEST_LIST ${list})
  set(props "LABELS \"${labels}\"")
  if(env)
    string(APPEND props " ENVIRONMENT \"${env}\"")
  endif()
  set(script ${CMAKE_CURRENT_BINARY_DIR}/${list}_properties.cmake)
  file(WRITE ${script} "if(${list})\n  set_tests_properties(\${${list}} PROPERTIES ${props})\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
endfunction()

add_subdirectory(support)
add_subdirectory(unit)
add_subdirectory(stress)
add_subdirectory(integration)
if(DRIFT_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Everything the ThreadSanitizer job builds: the targets whose tests carry label "tsan".
get_property(_tsan_targets GLOBAL PROPERTY DRIFT_TSAN_TARGETS)
add_custom_target(tsan_tests)
if(_tsan_targets)
  add_dependencies(tsan_tests ${_tsan_targets})
endif()
file(WRITE ${PROJECT_BINARY_DIR}/tsan_targets.txt "${_tsan_targets}\n")
