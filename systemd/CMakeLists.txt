# Install rules of the driftd service and its vision process: binaries, systemd units, sysusers/tmpfiles, example
# configs under /etc/driftd, the operations guide. Everything is in the component "driftd"
# (the .deb packs that component only). See docs/operations.md.

install(TARGETS driftd driftctl drift-vision RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT driftd)
install(FILES driftd.sysusers DESTINATION lib/sysusers.d RENAME driftd.conf COMPONENT driftd)
install(FILES driftd.tmpfiles DESTINATION lib/tmpfiles.d RENAME driftd.conf COMPONENT driftd)
install(FILES ${PROJECT_SOURCE_DIR}/docs/operations.md DESTINATION ${CMAKE_INSTALL_DOCDIR}
        COMPONENT driftd)

# /etc/driftd/driftd.yaml, the config of driftd.service: the simulated robot (config/sim-trajectory.yaml)
# with a segment the driftd group may open (0660), so operators in the group can run driftctl.
set(_sim ${PROJECT_SOURCE_DIR}/config/sim-trajectory.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_sim})
file(READ ${_sim} _sim_text)
string(REGEX REPLACE "mode: 0600[^\n]*"
       "mode: 0660           # the driftd group may observe and estop/reset (driftctl)"
       _svc_text "${_sim_text}")
if(_svc_text STREQUAL _sim_text)
  message(FATAL_ERROR "systemd/CMakeLists.txt: config/sim-trajectory.yaml has no 'mode: 0600' line to "
                      "turn into the service's 0660; update this rule")
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/driftd.yaml
     "# /etc/driftd/driftd.yaml: the instance of driftd.service (installed from config/sim-trajectory.yaml:\n"
     "# the simulated robot until you edit it for your robot; see docs/operations.md).\n"
     "${_svc_text}")

# Units and configs are placed at install time: their paths depend on the prefix actually
# installed to (cmake --install --prefix, or /usr inside cpack), and /etc is outside /usr.
install(CODE "
  set(DRIFT_SRC_DIR \"${CMAKE_CURRENT_SOURCE_DIR}\")
  set(DRIFT_CONFIG_DIR \"${PROJECT_SOURCE_DIR}/config\")
  set(DRIFT_GEN_DIR \"${CMAKE_CURRENT_BINARY_DIR}\")
  set(DRIFT_REL_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
  set(DRIFT_REL_DOCDIR \"${CMAKE_INSTALL_DOCDIR}\")
  include(\"${CMAKE_CURRENT_SOURCE_DIR}/install_units.cmake\")
" COMPONENT driftd)
