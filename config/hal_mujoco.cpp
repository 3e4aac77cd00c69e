#include "config/hal_mujoco.hpp"

#include <cmath>
#include <set>

#include "config/section_parsers.hpp"

namespace drift::config {

namespace {

std::vector<double> rangeOr(YamlNode& n, const std::string& key,
                            const std::vector<double>& fallback) {
  auto v = n.getOr<std::vector<double>>(key, fallback);
  require(v.size() == 2 && std::isfinite(v[0]) && std::isfinite(v[1]) && v[0] <= v[1],
          n.childOr(key), "must be [min, max] with min <= max");
  return v;
}

MujocoCameraConfig parseCamera(YamlNode e) {
  MujocoCameraConfig c;
  c.name = e.get<std::string>("name");
  require(!c.name.empty() && c.name.size() <= 31, e.child("name"), "must be 1..31 characters");
  c.fps = e.getOr<double>("fps", c.fps);
  require(std::isfinite(c.fps) && c.fps > 0.0 && c.fps <= 240.0, e.childOr("fps"),
          "must be in (0, 240]");
  c.width = e.getOr<uint32_t>("width", c.width);
  c.height = e.getOr<uint32_t>("height", c.height);
  require(c.width >= 16 && c.width <= 1920 && c.height >= 16 && c.height <= 1080, e,
          "width and height must be in [16, 1920] x [16, 1080]");
  e.finish();
  return c;
}

}  // namespace

MujocoHalConfig parseMujocoHal(YamlNode n, const Config& cfg) {
  if (!n.isMap()) n.fail("must be a map");
  MujocoHalConfig c;
  c.model = cfg.resolvePath(n.get<std::string>("model"));
  c.seed = n.getOr<uint64_t>("seed", c.seed);
  c.substeps = n.getOr<uint32_t>("substeps", c.substeps);
  require(c.substeps >= 1 && c.substeps <= 100, n.childOr("substeps"), "must be in [1, 100]");
  c.gravity_compensation = n.getOr<bool>("gravity_compensation", c.gravity_compensation);
  c.initial_position = n.getOr<std::vector<double>>("initial_position", {});
  if (!c.initial_position.empty()) {
    YamlNode ip = n.child("initial_position");
    require(c.initial_position.size() == cfg.robot.joints.size(), ip,
            "needs one value per joint (" + std::to_string(cfg.robot.joints.size()) + ")");
    for (size_t i = 0; i < c.initial_position.size(); ++i) {
      const auto& j = cfg.robot.joints[i];
      require(c.initial_position[i] >= j.position_min && c.initial_position[i] <= j.position_max,
              ip, "value for joint '" + j.name + "' is outside its position limits");
    }
  }
  c.cube_x = rangeOr(n, "cube_x", {0.38, 0.52});
  c.cube_y = rangeOr(n, "cube_y", {0.08, 0.22});
  c.cube_yaw = n.getOr<double>("cube_yaw", c.cube_yaw);
  require(std::isfinite(c.cube_yaw) && c.cube_yaw >= 0.0 && c.cube_yaw <= 3.15,
          n.childOr("cube_yaw"), "must be in [0, pi]");
  YamlNode cams = n.childOr("cameras");
  if (!cams.isNull()) {
    if (!cams.isSequence()) cams.fail("must be a list");
    std::set<std::string> names;
    for (YamlNode e : cams.elements()) {
      c.cameras.push_back(parseCamera(e));
      require(names.insert(c.cameras.back().name).second, e.child("name"),
              "camera '" + c.cameras.back().name + "' is listed twice");
      require(c.cameras.back().width == c.cameras.front().width &&
                  c.cameras.back().height == c.cameras.front().height,
              e, "every camera has the size of the first: the observation board holds one size");
    }
    require(c.cameras.size() <= 8, cams, "at most 8 cameras");
  }
  c.observation_board = n.getOr<std::string>("observation_board", cfg.queue.shm_name + "-obs");
  require(c.observation_board.size() >= 2 && c.observation_board[0] == '/' &&
              c.observation_board.find('/', 1) == std::string::npos,
          n.childOr("observation_board"), "must be a POSIX shm name: '/' then no other '/'");
  n.finish();
  return c;
}

MujocoExpertConfig parseMujocoExpert(YamlNode n, const Config& cfg) {
  MujocoExpertConfig e;
  if (n.isNull()) return e;
  e.speed = n.getOr<double>("speed", e.speed);
  require(std::isfinite(e.speed) && e.speed >= 0.25 && e.speed <= 4.0, n.childOr("speed"),
          "must be in [0.25, 4]");
  e.republish_rows = n.getOr<uint32_t>("republish_rows", 0);
  require(e.republish_rows < cfg.queue.horizon, n.childOr("republish_rows"),
          "must be below queue.horizon (" + std::to_string(cfg.queue.horizon) + ")");
  n.finish();
  return e;
}

}  // namespace drift::config
