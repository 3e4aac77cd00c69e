# Runs at install time (from systemd/CMakeLists.txt): configures the unit files for the prefix
# being installed to and installs them, the sysusers-created directories' configs and the
# example configs. Like GNUInstallDirs, prefix /usr (or /) puts configs in /etc/driftd,
# any other prefix in <prefix>/etc/driftd.

set(_prefix "${CMAKE_INSTALL_PREFIX}")
string(REGEX REPLACE "/+$" "" _prefix "${_prefix}")
if(_prefix STREQUAL "/usr" OR _prefix STREQUAL "")
  set(DRIFT_CONFDIR "/etc/driftd")
else()
  set(DRIFT_CONFDIR "${_prefix}/etc/driftd")
endif()
set(DRIFT_BINDIR "${_prefix}/${DRIFT_REL_BINDIR}")
set(DRIFT_DOCDIR "${_prefix}/${DRIFT_REL_DOCDIR}")
set(_unitdir "${_prefix}/lib/systemd/system")

# One folder per destination: concurrent installs (cpack and a test) must not share files.
string(MD5 _key "$ENV{DESTDIR}|${_prefix}")
set(_gen "${DRIFT_GEN_DIR}/units-${_key}")
foreach(unit driftd.service driftd@.service drift-vision.service drift-vision@.service)
  configure_file("${DRIFT_SRC_DIR}/${unit}.in" "${_gen}/${unit}" @ONLY)
  file(INSTALL DESTINATION "${_unitdir}" TYPE FILE FILES "${_gen}/${unit}")
endforeach()

file(INSTALL DESTINATION "${DRIFT_CONFDIR}" TYPE FILE FILES "${DRIFT_GEN_DIR}/driftd.yaml"
     "${DRIFT_CONFIG_DIR}/sim-trajectory.yaml")
# Only the trajectory the installed configs use (systemd/debian/conffiles lists the same files).
file(INSTALL DESTINATION "${DRIFT_CONFDIR}/trajectories" TYPE FILE
     FILES "${DRIFT_CONFIG_DIR}/trajectories/sim_reach.csv")
