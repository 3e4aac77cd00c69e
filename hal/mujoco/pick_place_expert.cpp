#include "hal/mujoco/pick_place_expert.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace drift::hal {

namespace {

constexpr double kOpen = 0.04;      // m per finger: 8 cm between the fingers
constexpr double kClosed = 0.0;     // beyond the cube: the servo squeezes at its force limit
constexpr double kAbove = 0.10;     // m above the grasp / place height
constexpr double kGraspDz = 0.005;  // tcp above the cube's centre at the grasp
constexpr double kPlaceDz = 0.012;  // ... when placing (the cube drops the last millimetres)

double wrapPi(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}

// The finger axis that closes on two faces of a cube of yaw `cube_yaw`, nearest to `natural`
// (the axis the wrist has with wrist_2 = wrist_3 = 0 when the arm points at the cube).
double graspYaw(double cube_yaw, double natural) {
  double best = cube_yaw;
  for (int k = 0; k < 4; ++k) {
    const double c = cube_yaw + k * std::numbers::pi / 2;
    if (std::abs(wrapPi(c - natural)) < std::abs(wrapPi(best - natural))) best = c;
  }
  return natural + wrapPi(best - natural);
}

}  // namespace

void sampleExpertPlan(const std::vector<ExpertKeyframe>& plan, double t, double* q) noexcept {
  if (plan.empty()) return;
  size_t i = 1;
  while (i < plan.size() && plan[i].t <= t)
    ++i;
  if (i >= plan.size()) {
    std::copy(plan.back().q.begin(), plan.back().q.end(), q);
    return;
  }
  const ExpertKeyframe& a = plan[i - 1];
  const ExpertKeyframe& b = plan[i];
  const double tau = std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0);
  const double t3 = tau * tau * tau;
  const double s = t3 * (10.0 - 15.0 * tau + 6.0 * tau * tau);  // minimum jerk
  if (b.path.empty()) {
    for (size_t j = 0; j < a.q.size(); ++j)
      q[j] = a.q[j] + s * (b.q[j] - a.q[j]);
    return;
  }
  // Points 0..n: a.q, then the path; s in [0, 1] runs along them.
  const size_t n = b.path.size();
  const double u = s * static_cast<double>(n);
  const size_t m = std::min(n - 1, static_cast<size_t>(u));
  const double f = u - static_cast<double>(m);
  const std::vector<double>& p0 = m == 0 ? a.q : b.path[m - 1];
  const std::vector<double>& p1 = b.path[m];
  for (size_t j = 0; j < a.q.size(); ++j)
    q[j] = p0[j] + f * (p1[j] - p0[j]);
}

Result<std::unique_ptr<PickPlaceExpert>> PickPlaceExpert::create(const std::string& mjcf,
                                                                 const config::RobotConfig& robot) {
  std::unique_ptr<PickPlaceExpert> e(new PickPlaceExpert());
  auto m = loadMjcf(mjcf);
  if (!m) return makeError(m.error());
  e->model_ = std::move(m.value());
  auto ix = indexScene(e->model_.get(), robot, mjcf);
  if (!ix) return makeError(ix.error());
  e->ix_ = std::move(ix.value());
  auto d = makeMjData(e->model_.get());
  if (!d) return makeError(d.error());
  e->data_ = std::move(d.value());
  e->robot_ = robot;
  for (size_t i = 0; i < robot.joints.size(); ++i) {
    if (robot.joints[i].name == "gripper") {
      e->gripper_ = static_cast<int>(i);
    } else {
      e->arm_.push_back(static_cast<int>(i));
    }
  }
  if (e->gripper_ < 0) {
    return makeError(
        "mujoco_expert: robot: has no joint named 'gripper' (the expert opens and "
        "closes it)");
  }
  if (e->arm_.size() < 6) {
    return makeError(
        "mujoco_expert: needs at least 6 arm joints for a pose (position and "
        "orientation) of the tcp");
  }
  return e;
}

bool PickPlaceExpert::solveIk(const double pos[3], double yaw, std::vector<double>& q) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const auto na = static_cast<Eigen::Index>(arm_.size());
  // Target axes of the tcp frame: x (the tool) down, y (the finger axis) at `yaw`.
  const Eigen::Vector3d tx(0, 0, -1);
  const Eigen::Vector3d ty(std::cos(yaw), std::sin(yaw), 0);
  const Eigen::Vector3d tz = tx.cross(ty);
  std::vector<double> jacp(3 * static_cast<size_t>(m->nv));
  std::vector<double> jacr(3 * static_cast<size_t>(m->nv));
  Eigen::MatrixXd j(6, na);
  Eigen::Matrix<double, 6, 1> e;
  for (int it = 0; it < 400; ++it) {
    for (size_t i = 0; i < q.size(); ++i)
      d->qpos[ix_.qpos[i]] = q[i];
    mj_kinematics(m, d);
    mj_comPos(m, d);
    const double* p = d->site_xpos + 3 * static_cast<ptrdiff_t>(ix_.tcp_site);
    const double* r = d->site_xmat + 9 * static_cast<ptrdiff_t>(ix_.tcp_site);  // row-major
    const Eigen::Vector3d ax(r[0], r[3], r[6]);
    const Eigen::Vector3d ay(r[1], r[4], r[7]);
    const Eigen::Vector3d az(r[2], r[5], r[8]);
    const Eigen::Vector3d ep(pos[0] - p[0], pos[1] - p[1], pos[2] - p[2]);
    const Eigen::Vector3d er = 0.5 * (ax.cross(tx) + ay.cross(ty) + az.cross(tz));
    last_ep_ = ep.norm();
    last_er_ = er.norm();
    if (last_ep_ < 1e-4 && last_er_ < 1e-3) return true;
    e << ep, er;
    mj_jacSite(m, d, jacp.data(), jacr.data(), ix_.tcp_site);
    for (Eigen::Index c = 0; c < na; ++c) {
      const int v = ix_.dof[static_cast<size_t>(arm_[static_cast<size_t>(c)])];
      for (int k = 0; k < 3; ++k) {
        const size_t at =
            static_cast<size_t>(k) * static_cast<size_t>(m->nv) + static_cast<size_t>(v);
        j(k, c) = jacp[at];
        j(3 + k, c) = jacr[at];
      }
    }
    // Damped least squares: stays finite near singular poses.
    const Eigen::Matrix<double, 6, 6> a =
        j * j.transpose() + 1e-4 * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd dq = j.transpose() * a.ldlt().solve(e);
    const double n = dq.norm();
    if (n > 0.2) dq *= 0.2 / n;
    for (Eigen::Index c = 0; c < na; ++c) {
      const auto i = static_cast<size_t>(arm_[static_cast<size_t>(c)]);
      const auto& jc = robot_.joints[i];
      // 1 mrad inside the limits: the executor rejects rows outside them.
      q[i] = std::clamp(q[i] + dq(c), jc.position_min + 1e-3, jc.position_max - 1e-3);
    }
  }
  return false;
}

Result<std::vector<ExpertKeyframe>> PickPlaceExpert::plan(const SceneTruth& truth, double speed) {
  const size_t n = robot_.joints.size();
  std::vector<double> q(truth.q.begin(), truth.q.begin() + static_cast<ptrdiff_t>(n));
  const auto& c = truth.cube_pos;
  const auto& w = truth.cube_quat;
  const double cube_yaw =
      std::atan2(2 * (w[0] * w[3] + w[1] * w[2]), 1 - 2 * (w[2] * w[2] + w[3] * w[3]));
  const double* tgt = model_->site_pos + 3 * static_cast<ptrdiff_t>(ix_.target_site);
  const double yaw_pick = graspYaw(cube_yaw, std::atan2(c[1], c[0]) + std::numbers::pi / 2);
  // The cube is square: any quarter turn of the grasp yaw puts it down as well; take the one
  // nearest to the wrist's natural yaw over the target.
  const double yaw_place = graspYaw(yaw_pick, std::atan2(tgt[1], tgt[0]) + std::numbers::pi / 2);
  const double z_grasp = c[2] + kGraspDz;
  const double z_place = model_->body_pos[3 * static_cast<ptrdiff_t>(ix_.cube_body) + 2] + kPlaceDz;

  // The tcp pose of the start: forward kinematics of the measured joints.
  for (size_t i = 0; i < n; ++i)
    data_->qpos[ix_.qpos[i]] = q[i];
  mj_kinematics(model_.get(), data_.get());
  const double* p0 = data_->site_xpos + 3 * static_cast<ptrdiff_t>(ix_.tcp_site);
  const double* r0 = data_->site_xmat + 9 * static_cast<ptrdiff_t>(ix_.tcp_site);
  std::array<double, 3> cur{p0[0], p0[1], p0[2]};
  double cur_yaw = std::atan2(r0[4], r0[1]);  // the finger axis (tcp y) in the horizontal plane

  std::vector<ExpertKeyframe> out;
  std::vector<std::vector<double>> path;
  double t = 0.0;
  auto add = [&](double dt, const char* phase) {
    t += dt / speed;
    out.push_back({t, q, phase, std::move(path)});
    path.clear();
  };
  // A straight line of the tcp from the current pose, IK every centimetre (and every 3 degrees
  // of yaw).
  auto reach = [&](double x, double y, double z, double yaw, const char* phase) -> Result<void> {
    const double d = std::hypot(x - cur[0], y - cur[1], z - cur[2]);
    const double dyaw = yaw - cur_yaw;
    const int steps =
        std::max(1, static_cast<int>(std::ceil(std::max(d / 0.01, std::abs(dyaw) / 0.05))));
    for (int k = 1; k <= steps; ++k) {
      const double f = static_cast<double>(k) / steps;
      const double p[3] = {cur[0] + f * (x - cur[0]), cur[1] + f * (y - cur[1]),
                           cur[2] + f * (z - cur[2])};
      if (!solveIk(p, cur_yaw + f * dyaw, q)) {
        return makeError(std::string("mujoco_expert: the IK cannot follow the line to the '") +
                         phase + "' pose (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                         std::to_string(z) + ") at " + std::to_string(f) +
                         " of the way, residual " + std::to_string(last_ep_) + " m, " +
                         std::to_string(last_er_) + " rad");
      }
      path.push_back(q);
    }
    cur = {x, y, z};
    cur_yaw = yaw;
    return {};
  };
  out.push_back({0.0, q, "start", {}});
  q[static_cast<size_t>(gripper_)] = kOpen;
  if (auto r = reach(c[0], c[1], z_grasp + kAbove, yaw_pick, "above cube"); !r)
    return makeError(r.error());
  add(1.6, "above cube");
  if (auto r = reach(c[0], c[1], z_grasp, yaw_pick, "grasp"); !r) return makeError(r.error());
  add(1.0, "grasp");
  add(0.3, "settle");
  q[static_cast<size_t>(gripper_)] = kClosed;
  add(0.7, "close");
  if (auto r = reach(c[0], c[1], z_grasp + kAbove, yaw_pick, "lift"); !r)
    return makeError(r.error());
  add(1.0, "lift");
  if (auto r = reach(tgt[0], tgt[1], z_place + kAbove, yaw_place, "above target"); !r)
    return makeError(r.error());
  add(1.6, "above target");
  if (auto r = reach(tgt[0], tgt[1], z_place, yaw_place, "place"); !r) return makeError(r.error());
  add(1.0, "place");
  q[static_cast<size_t>(gripper_)] = kOpen;
  add(0.6, "open");
  if (auto r = reach(tgt[0], tgt[1], z_place + kAbove, yaw_place, "retreat"); !r)
    return makeError(r.error());
  add(0.9, "retreat");
  return out;
}

}  // namespace drift::hal
