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
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)

add_subdirectory(base)
add_subdirectory(config)
add_subdirectory(comms)
add_subdirectory(hal)
add_subdirectory(rt)
add_subdirectory(policy)
add_subdirectory(vision)
add_subdirectory(record)
add_subdirectory(daemon)
add_subdirectory(tools/shm_atomics)

if(DRIFT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# --- install and packaging (systemd/, docs/operations.md) ---
# `install` must not build every target of the tree first: the driftd component needs only
# driftd, driftctl and drift-vision (CPack's preinstall step honours this too).
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)
add_subdirectory(systemd)
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME drift-rt)
set(CPACK_PACKAGE_VENDOR drift-rt)
set(CPACK_PACKAGE_CONTACT "drift-rt maintainers <drift-rt@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_SET_DESTDIR ON)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL driftd)
set(CPACK_COMPONENTS_GROUPING ALL_COMPONENTS_IN_ONE)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/systemd/debian/conffiles ${PROJECT_SOURCE_DIR}/systemd/debian/postinst
    ${PROJECT_SOURCE_DIR}/systemd/debian/prerm ${PROJECT_SOURCE_DIR}/systemd/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)
