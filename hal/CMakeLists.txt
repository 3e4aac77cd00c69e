# drift::hal_api — the RobotHal contract (the executor in rt/ drives it).
add_library(drift_hal_api robot_hal.cpp hal_counters.cpp)
add_library(drift::hal_api ALIAS drift_hal_api)
target_include_directories(drift_hal_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(drift_hal_api PUBLIC drift::base drift::config)
drift_target_defaults(drift_hal_api)

# The simulated robot (mock HAL used by CI and by the other HALs' simulated peers).
add_library(drift_hal_sim sim/sim_robot.cpp)
add_library(drift::hal_sim ALIAS drift_hal_sim)
target_link_libraries(drift_hal_sim PUBLIC drift::base drift::hal_api)
drift_target_defaults(drift_hal_sim)

# Motors on CAN buses (comms/can) and their simulated counterparts for the mock bus.
add_library(drift_hal_can can/can_hal.cpp can/can_hal_rt.cpp can/can_hal_recovery.cpp can/can_hal_keepalive.cpp
            can/can_hal_log.cpp can/sim_motors.cpp)
add_library(drift::hal_can ALIAS drift_hal_can)
target_link_libraries(drift_hal_can PUBLIC drift::base drift::hal_api drift::comms_can)
drift_target_defaults(drift_hal_can)
add_executable(drift-canmotors can/drift_canmotors.cpp)
target_link_libraries(drift-canmotors PRIVATE drift::hal_can CLI11::CLI11)
drift_target_defaults(drift-canmotors)
install(TARGETS drift-canmotors RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_subdirectory(dds)

# The MuJoCo scene (model loading and checks, ground truth, success detector, scripted expert):
# shared by the MuJoCo HAL, policy.source mujoco_expert and drift-mujoco-demo.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(drift_mujoco_scene mujoco/scene.cpp mujoco/pick_place_expert.cpp)
add_library(drift::mujoco_scene ALIAS drift_mujoco_scene)
target_include_directories(drift_mujoco_scene SYSTEM PUBLIC ${MUJOCO_INCLUDE_DIR})
target_link_libraries(drift_mujoco_scene PUBLIC drift::base drift::config ${MUJOCO_LIBRARY}
                      PRIVATE Eigen3::Eigen)
drift_target_defaults(drift_mujoco_scene)

# The MuJoCo HAL with offscreen cameras (EGL surfaceless, Mesa) writing the observation board.
find_library(EGL_LIBRARY EGL REQUIRED)
find_library(OPENGL_GL_LIBRARY GL REQUIRED)
add_library(drift_hal_mujoco mujoco/mujoco_hal.cpp mujoco/renderer.cpp mujoco/offscreen.cpp)
add_library(drift::hal_mujoco ALIAS drift_hal_mujoco)
target_link_libraries(drift_hal_mujoco PUBLIC drift::hal_api drift::mujoco_scene drift::boards
                      PRIVATE ${EGL_LIBRARY} ${OPENGL_GL_LIBRARY} Threads::Threads)
drift_target_defaults(drift_hal_mujoco)

# drift::hal — every HAL plus the factory that picks one from the config.
add_library(drift_hal hal_factory.cpp)
add_library(drift::hal ALIAS drift_hal)
target_link_libraries(drift_hal PUBLIC drift::hal_api drift::hal_sim drift::hal_dds drift::hal_can
                      drift::hal_mujoco)
drift_target_defaults(drift_hal)

add_executable(drift-mujoco-demo mujoco/drift_mujoco_demo.cpp)
target_link_libraries(drift-mujoco-demo PRIVATE drift::hal_mujoco CLI11::CLI11)
drift_target_defaults(drift-mujoco-demo)
install(TARGETS drift-mujoco-demo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
