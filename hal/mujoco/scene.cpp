#include "hal/mujoco/scene.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

namespace drift::hal {

namespace {

// The check compares numbers typed into two files (YAML and MJCF); MuJoCo parses them with
// strtod as yaml-cpp does, so equal text gives equal doubles. The relative slack only forgives
// a differently rounded spelling of the same value.
bool same(double a, double b) {
  return std::abs(a - b) <= 1e-9 * std::max({1.0, std::abs(a), std::abs(b)});
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

int requireId(const mjModel* m, int type, const char* name, const char* what,
              const std::string& path, std::string& err) {
  const int id = mj_name2id(m, type, name);
  if (id < 0 && err.empty()) {
    err =
        path + ": the scene has no " + what + " '" + name + "' (docs/mujoco.md, scene conventions)";
  }
  return id;
}

}  // namespace

Result<MjModelPtr> loadMjcf(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError("hal.mujoco.model: '" + path + "' is not a readable file");
  }
  std::array<char, 1024> err{};
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err.data(), static_cast<int>(err.size()));
  if (m == nullptr) {
    // MuJoCo's message names the element, and the line where its parser knows one, on lines
    // of their own: one line here, as every start-up error is.
    std::string msg(err.data());
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' '))
      msg.pop_back();
    for (auto p = msg.find('\n'); p != std::string::npos; p = msg.find('\n', p))
      msg.replace(p, 1, "; ");
    return makeError("hal.mujoco.model: '" + path + "': MuJoCo: " + msg);
  }
  return MjModelPtr(m);
}

Result<MjDataPtr> makeMjData(const mjModel* m) {
  mjData* d = mj_makeData(m);
  if (d == nullptr) return makeError("MuJoCo: mj_makeData failed (out of memory)");
  return MjDataPtr(d);
}

Result<SceneIndex> indexScene(const mjModel* m, const config::RobotConfig& robot,
                              const std::string& path) {
  SceneIndex ix;
  std::string err;
  for (const auto& j : robot.joints) {
    const std::string where = path + ": robot joint '" + j.name + "': ";
    const int a = mj_name2id(m, mjOBJ_ACTUATOR, j.name.c_str());
    if (a < 0) return makeError(where + "the scene has no actuator of that name");
    if (m->actuator_trntype[a] != mjTRN_JOINT) {
      return makeError(where + "its actuator must drive a joint");
    }
    const int jid = m->actuator_trnid[2 * a];
    const int type = m->jnt_type[jid];
    if (type != mjJNT_HINGE && type != mjJNT_SLIDE) {
      return makeError(where + "its actuator's joint must be a hinge or a slide");
    }
    if (m->actuator_gaintype[a] != mjGAIN_FIXED || m->actuator_biastype[a] != mjBIAS_AFFINE) {
      return makeError(where + "its actuator must be a PD servo (gaintype fixed, biastype affine)");
    }
    const double* g = m->actuator_gainprm + static_cast<ptrdiff_t>(a) * mjNGAIN;
    const double* b = m->actuator_biasprm + static_cast<ptrdiff_t>(a) * mjNBIAS;
    if (!same(g[0], j.kp) || !same(b[1], -j.kp) || b[0] != 0.0) {
      return makeError(where + "kp is " + num(j.kp) +
                       " in the config but the actuator has gainprm " + num(g[0]) +
                       " and biasprm " + num(b[0]) + " " + num(b[1]) +
                       " (want gainprm kp, biasprm 0 -kp -kd)");
    }
    if (!same(b[2], -j.kd)) {
      return makeError(where + "kd is " + num(j.kd) +
                       " in the config but the actuator's biasprm[2] is " + num(b[2]) +
                       " (want -kd)");
    }
    const double* fr = m->actuator_forcerange + 2 * static_cast<ptrdiff_t>(a);
    if (m->actuator_forcelimited[a] == 0 || !same(fr[0], -j.effort_max) ||
        !same(fr[1], j.effort_max)) {
      return makeError(where + "effort_limit is " + num(j.effort_max) +
                       " but the actuator's forcerange is " +
                       (m->actuator_forcelimited[a] != 0 ? num(fr[0]) + " " + num(fr[1])
                                                         : std::string("unlimited")));
    }
    const double* r = m->jnt_range + 2 * static_cast<ptrdiff_t>(jid);
    if (m->jnt_limited[jid] == 0 || !same(r[0], j.position_min) || !same(r[1], j.position_max)) {
      return makeError(where + "position_limits are [" + num(j.position_min) + ", " +
                       num(j.position_max) + "] but the scene's joint '" +
                       std::string(mj_id2name(m, mjOBJ_JOINT, jid)) + "' has range " +
                       (m->jnt_limited[jid] != 0 ? "[" + num(r[0]) + ", " + num(r[1]) + "]"
                                                 : std::string("unlimited")));
    }
    ix.actuator.push_back(a);
    ix.joint.push_back(jid);
    ix.qpos.push_back(m->jnt_qposadr[jid]);
    ix.dof.push_back(m->jnt_dofadr[jid]);
  }
  if (static_cast<size_t>(m->nu) != robot.joints.size()) {
    return makeError(path + ": the scene has " + std::to_string(m->nu) +
                     " actuators but robot: lists " + std::to_string(robot.joints.size()) +
                     " joints (one actuator per joint)");
  }
  ix.cube_body = requireId(m, mjOBJ_BODY, "cube", "body", path, err);
  ix.cube_geom = requireId(m, mjOBJ_GEOM, "cube", "geom", path, err);
  ix.target_site = requireId(m, mjOBJ_SITE, "target", "site", path, err);
  ix.tcp_site = requireId(m, mjOBJ_SITE, "tcp", "site", path, err);
  ix.finger_geom[0] = requireId(m, mjOBJ_GEOM, "finger_left", "geom", path, err);
  ix.finger_geom[1] = requireId(m, mjOBJ_GEOM, "finger_right", "geom", path, err);
  if (!err.empty()) return makeError(err);
  const int jnt = m->body_jntadr[ix.cube_body];
  if (m->body_jntnum[ix.cube_body] != 1 || m->jnt_type[jnt] != mjJNT_FREE) {
    return makeError(path + ": body 'cube' must have exactly one joint, a free joint");
  }
  ix.cube_qpos = m->jnt_qposadr[jnt];
  ix.cube_dof = m->jnt_dofadr[jnt];
  return ix;
}

void resetScene(const mjModel* m, mjData* d, const SceneIndex& ix,
                const config::MujocoHalConfig& cfg, const std::vector<double>& q) {
  mj_resetData(m, d);
  for (size_t i = 0; i < q.size() && i < ix.qpos.size(); ++i) {
    d->qpos[ix.qpos[i]] = q[i];
    d->ctrl[ix.actuator[i]] = q[i];
  }
  // One generator per reset, seeded by the config only: the same seed places the cube at the
  // same pose on the same build (std::uniform_real_distribution is the library's).
  std::mt19937_64 rng(cfg.seed);
  std::uniform_real_distribution<double> ux(cfg.cube_x[0], cfg.cube_x[1]);
  std::uniform_real_distribution<double> uy(cfg.cube_y[0], cfg.cube_y[1]);
  std::uniform_real_distribution<double> uyaw(-cfg.cube_yaw, cfg.cube_yaw);
  const double x = ux(rng);
  const double y = uy(rng);
  const double yaw = uyaw(rng);
  double* c = d->qpos + ix.cube_qpos;
  c[0] = x;
  c[1] = y;  // c[2]: the model's resting height
  c[3] = std::cos(yaw / 2);
  c[4] = 0.0;
  c[5] = 0.0;
  c[6] = std::sin(yaw / 2);
  mj_forward(m, d);
}

ContactCounts countContacts(const mjModel* m, const mjData* d, const SceneIndex& ix) noexcept {
  (void)m;
  ContactCounts c;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& k = d->contact[i];
    if (k.exclude != 0) continue;  // inside the margin only: no force
    ++c.total;
    const bool cube = k.geom1 == ix.cube_geom || k.geom2 == ix.cube_geom;
    if (!cube) continue;
    const int other = k.geom1 == ix.cube_geom ? k.geom2 : k.geom1;
    if (other == ix.finger_geom[0] || other == ix.finger_geom[1]) {
      ++c.fingers;
    } else {
      ++c.table;
    }
  }
  return c;
}

TaskState evaluateTask(const mjModel* m, const mjData* d, const SceneIndex& ix) noexcept {
  TaskState t;
  const double* p = d->xpos + 3 * static_cast<ptrdiff_t>(ix.cube_body);
  const double* s = d->site_xpos + 3 * static_cast<ptrdiff_t>(ix.target_site);
  const double* half = m->site_size + 3 * static_cast<ptrdiff_t>(ix.target_site);
  const double* rest = m->body_pos + 3 * static_cast<ptrdiff_t>(ix.cube_body);  // start height
  // The target site is axis-aligned (it is a region on the table, not an object).
  t.in_target = std::abs(p[0] - s[0]) <= half[0] && std::abs(p[1] - s[1]) <= half[1] &&
                std::abs(p[2] - rest[2]) <= 0.01;
  const double* v = d->qvel + ix.cube_dof;
  t.at_rest = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) < 0.02;
  t.released = countContacts(m, d, ix).fingers == 0;
  return t;
}

}  // namespace drift::hal
