#pragma once
// Waypoint trajectories for the `trajectory` chunk source.
//
// CSV: one waypoint per line, `t,q0,q1,...` (seconds, then one position per joint); a first
// line starting with a letter is a header and must name `t` and the joints in config order.
// YAML: `waypoints: [{t: 0.0, q: [..]}, ...]`. Times strictly increase; positions are finite
// and inside the joint limits. Between waypoints the path is a minimum-jerk segment (zero
// velocity and acceleration at every waypoint).

#include <string>
#include <vector>

#include "base/result.hpp"
#include "config/config.hpp"

namespace drift::policy {

struct Waypoint {
  double t = 0.0;
  std::vector<double> q;
};

class Trajectory {
 public:
  static Result<Trajectory> load(const std::string& path, const config::RobotConfig& robot);
  static Result<Trajectory> fromWaypoints(std::vector<Waypoint> w, const config::RobotConfig& robot,
                                          const std::string& origin);

  double duration() const { return wp_.back().t - wp_.front().t; }
  size_t joints() const { return wp_.front().q.size(); }
  const std::vector<Waypoint>& waypoints() const { return wp_; }
  // Position at time t (seconds from the first waypoint); loops if `loop`, else holds the end.
  void sample(double t, bool loop, double* q) const;

 private:
  std::vector<Waypoint> wp_;
};

// Minimum-jerk blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau in [0, 1].
inline double minJerk(double tau) {
  if (tau <= 0.0) return 0.0;
  if (tau >= 1.0) return 1.0;
  const double t3 = tau * tau * tau;
  return t3 * (10.0 - 15.0 * tau + 6.0 * tau * tau);
}

}  // namespace drift::policy
