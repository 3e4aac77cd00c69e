cmake_minimum_required(VERSION 3.25)
project(drift-rt VERSION 0.1.0 DESCRIPTION "Real-time control daemon for one-step drifting robot policies"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(DRIFT_WERROR "Treat compiler warnings as errors" OFF)
option(DRIFT_BUILD_TESTS "Build the unit and integration tests" ON)
option(DRIFT_BUILD_BENCH "Build the benchmarks under tests/bench" ON)

include(GNUInstallDirs)
include(cmake/DriftTargets.cmake)
include(cmake/DriftSanitizers.cmake)

find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_subdirectory(config)
add_subdirectory(comms)
add_subdirectory(hal)
add_subdirectory(rt)
add_subdirectory(policy)
add_subdirectory(daemon)

if(DRIFT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
