#include "hal/hal_factory.hpp"

#include "hal/can/can_hal.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/mujoco/mujoco_hal.hpp"
#include "hal/sim/sim_robot.hpp"

namespace drift::hal {

Result<std::unique_ptr<RobotHal>> makeHal(const config::Config& cfg) {
  if (cfg.hal.type == "sim") {
    return std::unique_ptr<RobotHal>(
        std::make_unique<SimRobot>(cfg.robot, cfg.hal.sim, cfg.rates.motorHz()));
  }
  if (cfg.hal.type == "can") return makeCanHal(cfg);
  if (cfg.hal.type == "dds") {
    if (!cfg.hal.dds)
      return makeError(cfg.file + ": hal.type is 'dds' but there is no hal.dds section");
    return std::unique_ptr<RobotHal>(std::make_unique<DdsHal>(*cfg.hal.dds, cfg.robot));
  }
  if (cfg.hal.type == "mujoco") {
    if (!cfg.hal.mujoco)
      return makeError(cfg.file + ": hal.type is 'mujoco' but there is no hal.mujoco section");
    return std::unique_ptr<RobotHal>(std::make_unique<MujocoHal>(cfg));
  }
  return makeError(cfg.file + ": hal.type '" + cfg.hal.type + "' is not available in this build");
}

}  // namespace drift::hal
