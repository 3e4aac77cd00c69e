#include "policy/source/trajectory_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

#include "config/yaml_node.hpp"

namespace drift::policy {

namespace {

std::string trim(const std::string& s) {
  size_t a = 0;
  size_t b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a])) != 0)
    ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1])) != 0)
    --b;
  return s.substr(a, b - a);
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ','))
    out.push_back(trim(cell));
  return out;
}

Result<Trajectory> loadCsv(const std::string& path, const config::RobotConfig& robot) {
  std::ifstream in(path);
  if (!in) return errnoError("trajectory file '" + path + "'");
  std::vector<Waypoint> wps;
  std::string line;
  int lineno = 0;
  const size_t n = robot.joints.size();
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto cells = splitCsv(t);
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (std::isalpha(static_cast<unsigned char>(t[0])) != 0) {
      if (!wps.empty()) return makeError(where + "header line after data");
      if (cells.size() != n + 1 || cells[0] != "t") {
        return makeError(where + "header must be 't' followed by the " + std::to_string(n) +
                         " joint names in config order");
      }
      for (size_t j = 0; j < n; ++j) {
        if (cells[j + 1] != robot.joints[j].name) {
          return makeError(where + "column " + std::to_string(j + 2) + " is '" + cells[j + 1] +
                           "', expected joint '" + robot.joints[j].name + "'");
        }
      }
      continue;
    }
    if (cells.size() != n + 1) {
      return makeError(where + "expected " + std::to_string(n + 1) +
                       " values (t + one per joint), got " + std::to_string(cells.size()));
    }
    Waypoint w;
    for (size_t c = 0; c < cells.size(); ++c) {
      double v = 0.0;
      try {
        size_t used = 0;
        v = std::stod(cells[c], &used);
        if (used != cells[c].size()) throw std::invalid_argument(cells[c]);
      } catch (const std::exception&) {
        return makeError(where + "column " + std::to_string(c + 1) + ": '" + cells[c] +
                         "' is not a number");
      }
      if (c == 0) {
        w.t = v;
      } else {
        w.q.push_back(v);
      }
    }
    wps.push_back(std::move(w));
  }
  return Trajectory::fromWaypoints(std::move(wps), robot, path);
}

Result<Trajectory> loadYaml(const std::string& path, const config::RobotConfig& robot) {
  try {
    config::YamlNode root(YAML::LoadFile(path), "", path);
    std::vector<Waypoint> wps;
    for (auto e : root.child("waypoints").elements()) {
      Waypoint w;
      w.t = e.get<double>("t");
      w.q = e.get<std::vector<double>>("q");
      if (w.q.size() != robot.joints.size()) {
        e.child("q").fail("needs one position per joint (" + std::to_string(robot.joints.size()) +
                          ")");
      }
      e.finish();
      wps.push_back(std::move(w));
    }
    root.finish();
    return Trajectory::fromWaypoints(std::move(wps), robot, path);
  } catch (const config::ConfigError& e) {
    return makeError(e.what());
  } catch (const YAML::Exception& e) {
    return makeError(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

}  // namespace

Result<Trajectory> Trajectory::load(const std::string& path, const config::RobotConfig& robot) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext == "csv") return loadCsv(path, robot);
  if (ext == "yaml" || ext == "yml") return loadYaml(path, robot);
  return makeError("trajectory file '" + path + "': extension must be .csv, .yaml or .yml");
}

Result<Trajectory> Trajectory::fromWaypoints(std::vector<Waypoint> w,
                                             const config::RobotConfig& robot,
                                             const std::string& origin) {
  if (w.size() < 2) return makeError("trajectory '" + origin + "': needs at least 2 waypoints");
  for (size_t i = 0; i < w.size(); ++i) {
    const std::string where = "trajectory '" + origin + "' waypoint " + std::to_string(i) + ": ";
    if (!std::isfinite(w[i].t)) return makeError(where + "time is not finite");
    if (i > 0 && !(w[i].t > w[i - 1].t)) return makeError(where + "times must strictly increase");
    if (w[i].q.size() != robot.joints.size()) return makeError(where + "wrong number of positions");
    for (size_t j = 0; j < w[i].q.size(); ++j) {
      const auto& jc = robot.joints[j];
      if (!std::isfinite(w[i].q[j]) || w[i].q[j] < jc.position_min || w[i].q[j] > jc.position_max) {
        return makeError(where + "position of joint '" + jc.name + "' is outside its limits");
      }
    }
  }
  Trajectory t;
  t.wp_ = std::move(w);
  return t;
}

void Trajectory::sample(double t, bool loop, double* q) const {
  const double t0 = wp_.front().t;
  double rel = t;
  const double d = duration();
  if (loop) {
    rel = std::fmod(rel, d);
    if (rel < 0) rel += d;
  }
  rel = std::clamp(rel, 0.0, d);
  const double abs_t = t0 + rel;
  auto it = std::upper_bound(wp_.begin(), wp_.end(), abs_t,
                             [](double v, const Waypoint& w) { return v < w.t; });
  if (it == wp_.end()) {
    std::copy(wp_.back().q.begin(), wp_.back().q.end(), q);
    return;
  }
  if (it == wp_.begin()) {
    std::copy(wp_.front().q.begin(), wp_.front().q.end(), q);
    return;
  }
  const Waypoint& b = *it;
  const Waypoint& a = *(it - 1);
  const double s = minJerk((abs_t - a.t) / (b.t - a.t));
  for (size_t j = 0; j < a.q.size(); ++j)
    q[j] = a.q[j] + s * (b.q[j] - a.q[j]);
}

}  // namespace drift::policy
