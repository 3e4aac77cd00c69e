#include "tests/bench/eval/sweeps.hpp"

#include <yaml-cpp/yaml.h>
#include <chrono>
#include <cstdio>
#include <filesystem>

namespace drift::eval {

namespace {

void progress(const EvalOptions& o, const std::string& what, const CellStats& c, double secs) {
  if (!o.verbose) return;
  std::fprintf(stderr,
               "drift_eval: %-40s %u ep, %5llu handoffs, dpos mean %.5f, underruns %llu, goals "
               "%.2f/%u (%.1fs)\n",
               what.c_str(), c.episodes, static_cast<unsigned long long>(c.handoffs), c.dpos.mean,
               static_cast<unsigned long long>(c.underruns), c.goals_mean, c.goals_target, secs);
}

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

const std::vector<policy::HandoffStrategy>& allStrategies() {
  static const std::vector<policy::HandoffStrategy> s = {
      policy::HandoffStrategy::kPrefixCopy, policy::HandoffStrategy::kReplace,
      policy::HandoffStrategy::kBlend, policy::HandoffStrategy::kEnsemble,
      policy::HandoffStrategy::kDropDelay};
  return s;
}

std::vector<LatencyProfile> latencyProfiles() {
  std::vector<LatencyProfile> p(3);
  p[0].name = "fixed";
  p[0].label = "fixed 5";
  p[0].injection.mode = policy::LatencyMode::kFixed;
  p[0].injection.steps = 5;
  p[1].name = "uniform";
  p[1].label = "uniform 3..8";
  p[1].injection.mode = policy::LatencyMode::kUniform;
  p[1].injection.min_steps = 3;
  p[1].injection.max_steps = 8;
  p[2].name = "lognormal";
  p[2].label = "lognormal median 4, sigma 0.6, cap 20";
  p[2].injection.mode = policy::LatencyMode::kLogNormal;
  p[2].injection.median_steps = 4;
  p[2].injection.sigma = 0.6;
  p[2].injection.cap_steps = 20;
  for (size_t i = 0; i < p.size(); ++i)
    p[i].injection.seed = 11 + i;
  return p;
}

const LatencyProfile* findProfile(const std::vector<LatencyProfile>& p, const std::string& name) {
  for (const LatencyProfile& x : p) {
    if (x.name == name) return &x;
  }
  return nullptr;
}

config::Config withoutAccelerationLimits(const config::Config& cfg) {
  config::Config c = cfg;
  for (config::JointConfig& j : c.robot.joints)
    j.acceleration_max = 0.0;
  return c;
}

Result<policy::SceneConfig> loadScene(const std::string& path, size_t joints) {
  policy::SceneConfig sc;
  if (path.empty() || !std::filesystem::exists(path)) return sc;
  try {
    const YAML::Node n = YAML::LoadFile(path);
    for (const YAML::Node& g : n["goals"]) {
      sc.goals.push_back(g.as<std::vector<double>>());
      if (sc.goals.back().size() != joints) {
        return makeError(path + ": a goal needs " + std::to_string(joints) + " positions");
      }
    }
    if (n["goal_tolerance"]) sc.goal_tolerance = n["goal_tolerance"].as<double>();
    if (n["goal_hold_s"]) sc.goal_hold_s = n["goal_hold_s"].as<double>();
    if (n["task_id"]) sc.task_id = n["task_id"].as<int>();
  } catch (const YAML::Exception& e) {
    return makeError(path + ": " + e.what());
  }
  return sc;
}

CellStats runCell(const config::Config& cfg, const policy::WorkerConfig& w, EpisodeSpec spec,
                  uint32_t episodes, EpisodeResult* example) {
  std::vector<EpisodeResult> eps;
  const uint64_t base = spec.seed;
  for (uint32_t e = 0; e < episodes; ++e) {
    spec.seed = base + e;
    spec.keep_trace = example != nullptr && e == 0;
    EpisodeResult r = runEpisode(cfg, w, spec);
    if (spec.keep_trace) *example = r;
    r.cmd = {};
    r.tick_seq = {};
    r.chunks = {};
    eps.push_back(std::move(r));
  }
  return aggregate(eps);
}

EvalResults runAll(const config::Config& cfg, const policy::WorkerConfig& w, const EvalOptions& o) {
  EvalResults res;
  res.base_horizon = cfg.queue.horizon;
  const std::vector<LatencyProfile> profiles = latencyProfiles();
  EpisodeSpec base;
  base.seed = o.seed;
  base.goals = o.goals;
  base.max_seconds = o.episode_s;
  base.planner = "scripted";

  auto strategySweep = [&](const config::Config& c, const char* tag,
                           std::vector<StrategyCell>& out) {
    for (const LatencyProfile& lp : profiles) {
      for (policy::HandoffStrategy s : allStrategies()) {
        const auto t0 = std::chrono::steady_clock::now();
        StrategyCell cell;
        cell.strategy = s;
        cell.latency = lp;
        EpisodeSpec spec = base;
        spec.strategy = s;
        spec.latency = lp;
        cell.stats = runCell(c, w, spec, o.episodes, &cell.example);
        progress(o, std::string(tag) + policy::toString(s) + " / " + lp.label, cell.stats,
                 since(t0));
        out.push_back(std::move(cell));
      }
    }
  };
  if (o.strategy_sweep) {
    strategySweep(cfg, "", res.strategy);
    if (o.filter_isolation) {
      strategySweep(withoutAccelerationLimits(cfg), "no-accel ", res.strategy_no_accel);
    }
  }

  if (o.horizon_sweep) {
    const LatencyProfile* lp = findProfile(profiles, o.horizon_latency);
    if (lp == nullptr) lp = &profiles[1];
    const config::Config no_accel = withoutAccelerationLimits(cfg);
    for (const bool na : {false, true}) {
      if (na && !o.filter_isolation) break;
      for (ReplanMode mode : {ReplanMode::kSync, ReplanMode::kAsync}) {
        for (uint32_t n : o.horizons) {
          const auto t0 = std::chrono::steady_clock::now();
          EpisodeSpec spec = base;
          spec.strategy = policy::HandoffStrategy::kPrefixCopy;
          spec.latency = *lp;
          spec.mode = mode;
          spec.exec_horizon = n;
          spec.horizon = o.sweep_horizon;
          HorizonCell cell;
          cell.mode = mode;
          cell.no_accel = na;
          cell.n = n;
          cell.stats = runCell(na ? no_accel : cfg, w, spec, o.episodes, nullptr);
          progress(o,
                   std::string(na ? "no-accel " : "") +
                       (mode == ReplanMode::kSync ? "sync" : "async") + " n=" + std::to_string(n),
                   cell.stats, since(t0));
          res.horizon.push_back(std::move(cell));
        }
      }
    }
  }

  if (o.head_sweep) {
    if (o.weights.empty()) {
      res.head_note = "not run: no --weights given";
    } else if (!std::filesystem::exists(o.weights)) {
      res.head_note = "not run: " + o.weights + " does not exist";
    } else {
      policy::WorkerConfig hw = w;
      hw.weights = o.weights;
      hw.stats = o.stats;
      res.head_note = "weights `" + o.weights + "`, " +
                      (o.head_scene.goals.empty() ? std::string("random goals from the seed")
                                                  : std::to_string(o.head_scene.goals.size()) +
                                                        " goals of its training scene") +
                      ", latency uniform 3..8";
      const config::Config no_accel = withoutAccelerationLimits(cfg);
      for (const bool na : {false, true}) {
        for (policy::HandoffStrategy s :
             {policy::HandoffStrategy::kPrefixCopy, policy::HandoffStrategy::kReplace}) {
          const auto t0 = std::chrono::steady_clock::now();
          EpisodeSpec spec = base;
          spec.planner = "head";
          spec.strategy = s;
          spec.latency = profiles[1];
          if (!o.head_scene.goals.empty()) {
            spec.scene = o.head_scene;
            spec.goals = static_cast<uint32_t>(o.head_scene.goals.size());
          }
          HeadCell cell;
          cell.strategy = s;
          cell.no_accel = na;
          cell.stats = runCell(na ? no_accel : cfg, hw, spec, o.head_episodes, nullptr);
          progress(o, std::string(na ? "no-accel " : "") + "head " + policy::toString(s),
                   cell.stats, since(t0));
          res.head.push_back(std::move(cell));
        }
      }
    }
  }
  return res;
}

}  // namespace drift::eval
