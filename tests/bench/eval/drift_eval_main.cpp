// drift_eval: the asynchronous-inference evaluation of issue 4 on the simulated robot, in
// simulated time. See docs/evaluation.md.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/bench/eval/plots.hpp"
#include "tests/bench/eval/report.hpp"
#include "tests/bench/eval/sweeps.hpp"

namespace {

constexpr const char* kUsage = R"(usage: drift_eval [options]
  --config PATH          robot config (default: config/sim.yaml of the source tree)
  --out DIR              results folder (default: results/eval)
  --seed N               first episode seed (default 1); episode e uses seed + e
  --episodes N           episodes per cell (default 5)
  --goals N              goals per episode (default 4)
  --episode-s S          time limit of an episode, simulated seconds (default 20)
  --sweep-horizon H      queue H of the execution-horizon sweep (default 64)
  --horizon-latency P    latency profile of that sweep: fixed | uniform | lognormal (default uniform)
  --horizons LIST        comma-separated n of that sweep (default 1,2,5,10,20,40)
  --weights PATH         DrifOv head weights (default: models/sim-demo/head.safetensors, else
                         the untrained head the build generates); --stats PATH its stats.json
  --head-episodes N      episodes of the head runs (default 3)
  --head-scene PATH      goals of the head runs (default: scene.yaml beside the weights;
                         "random": goals from the seed)
  --no-filter-isolation  skip the strategy sweep without acceleration limits
  --gain G --damping D --noise S   scripted reference policy (default 0.005, 0.15, 0.005 rad)
  --only LIST            strategy,horizon,head (default: all three)
  --benchmarks PATH      BENCHMARKS.md to update (default: the source tree's); --no-benchmarks
  --quiet                no progress lines
)";

bool fileExists(const std::string& p) {
  return !p.empty() && std::filesystem::exists(p);
}

std::vector<uint32_t> parseList(const std::string& s) {
  std::vector<uint32_t> out;
  size_t p = 0;
  while (p < s.size()) {
    const size_t q = s.find(',', p);
    out.push_back(static_cast<uint32_t>(std::stoul(s.substr(p, q - p))));
    p = q == std::string::npos ? s.size() : q + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace drift;
  const std::string src = DRIFT_EVAL_SOURCE_DIR;
  std::string config_path = src + "/config/sim.yaml";
  std::string out_dir = "results/eval";
  std::string benchmarks = src + "/BENCHMARKS.md";
  std::string only = "strategy,horizon,head";
  eval::EvalOptions o;
  double gain = 0.005, damping = 0.15, noise = 0.005;
  std::string command = "drift_eval";
  std::string head_scene;
  bool no_isolation = false;
  for (int i = 1; i < argc; ++i)
    command += std::string(" ") + argv[i];
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--config")
        config_path = next();
      else if (a == "--out")
        out_dir = next();
      else if (a == "--seed")
        o.seed = std::stoull(next());
      else if (a == "--episodes")
        o.episodes = static_cast<uint32_t>(std::stoul(next()));
      else if (a == "--goals")
        o.goals = static_cast<uint32_t>(std::stoul(next()));
      else if (a == "--episode-s")
        o.episode_s = std::stod(next());
      else if (a == "--sweep-horizon")
        o.sweep_horizon = static_cast<uint32_t>(std::stoul(next()));
      else if (a == "--horizon-latency")
        o.horizon_latency = next();
      else if (a == "--horizons")
        o.horizons = parseList(next());
      else if (a == "--weights")
        o.weights = next();
      else if (a == "--stats")
        o.stats = next();
      else if (a == "--head-scene")
        head_scene = next();
      else if (a == "--no-filter-isolation")
        no_isolation = true;
      else if (a == "--head-episodes")
        o.head_episodes = static_cast<uint32_t>(std::stoul(next()));
      else if (a == "--gain")
        gain = std::stod(next());
      else if (a == "--damping")
        damping = std::stod(next());
      else if (a == "--noise")
        noise = std::stod(next());
      else if (a == "--only")
        only = next();
      else if (a == "--benchmarks")
        benchmarks = next();
      else if (a == "--no-benchmarks")
        benchmarks.clear();
      else if (a == "--quiet")
        o.verbose = false;
      else if (a == "--help" || a == "-h") {
        std::fputs(kUsage, stdout);
        return 0;
      } else {
        throw std::invalid_argument("unknown option " + a);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drift_eval: %s\n%s", e.what(), kUsage);
    return 2;
  }
  if (o.episodes == 0 || o.goals == 0 || o.episode_s <= 0 || o.horizons.empty()) {
    std::fprintf(stderr,
                 "drift_eval: --episodes, --goals, --episode-s and --horizons must be positive\n");
    return 2;
  }
  o.strategy_sweep = only.find("strategy") != std::string::npos;
  o.horizon_sweep = only.find("horizon") != std::string::npos;
  o.head_sweep = only.find("head") != std::string::npos;

  auto cfg = config::loadConfig(config_path);
  if (!cfg) {
    std::fprintf(stderr, "drift_eval: %s\n", cfg.error().c_str());
    return 1;
  }
  policy::WorkerConfig w;
  w.delay.initial_steps = 8;  // as driftd's worker tests: never under-estimate at start
  if (cfg->policy.builtin) w = *cfg->policy.builtin;
  w.scripted_gain = gain;
  w.scripted_damping = damping;
  w.observation_noise = noise;

  if (o.head_sweep && o.weights.empty()) {
    for (const std::string& dir :
         {src + "/models/sim-demo",
          std::string(DRIFT_EVAL_BINARY_DIR) + "/tests/integration/worker/demo_model"}) {
      if (fileExists(dir + "/head.safetensors")) {
        o.weights = dir + "/head.safetensors";
        break;
      }
    }
    if (o.weights.empty() && fileExists(w.weights)) o.weights = w.weights;
  }
  if (!o.weights.empty() && o.stats.empty()) {
    o.stats = (std::filesystem::path(o.weights).parent_path() / "stats.json").string();
  }
  if (!o.weights.empty() && head_scene.empty()) {
    head_scene = (std::filesystem::path(o.weights).parent_path() / "scene.yaml").string();
  }
  if (!head_scene.empty() && head_scene != "random") {
    auto sc = eval::loadScene(head_scene, cfg->robot.joints.size());
    if (!sc) {
      std::fprintf(stderr, "drift_eval: %s\n", sc.error().c_str());
      return 1;
    }
    o.head_scene = sc.value();
  }
  if (no_isolation) o.filter_isolation = false;

  const auto t0 = std::chrono::steady_clock::now();
  const eval::EvalResults res = eval::runAll(cfg.value(), w, o);
  eval::ReportContext ctx;
  ctx.command = command;
  ctx.config_path = config_path;
  ctx.options = o;
  ctx.gain = gain;
  ctx.damping = damping;
  ctx.noise = noise;
  ctx.prefix_margin = w.prefix_margin;
  ctx.trigger_margin = w.trigger_margin;
  ctx.delay_window = w.delay.window;
  ctx.delay_initial = w.delay.initial_steps;
  ctx.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "drift_eval: cannot create %s: %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  const std::string report = eval::fullReport(res, ctx);
  std::ofstream(out_dir + "/report.md") << report;
  const std::vector<std::string> plots = eval::writePlots(res, out_dir);
  if (!benchmarks.empty() && !res.strategy.empty()) {
    if (auto r = eval::updateBenchmarks(benchmarks, eval::benchmarksSection(res, ctx)); !r) {
      std::fprintf(stderr, "drift_eval: %s\n", r.error().c_str());
      return 1;
    }
  }
  std::fputs(report.c_str(), stdout);
  std::fprintf(stderr, "drift_eval: wrote %s/report.md and %zu plots%s%s\n", out_dir.c_str(),
               plots.size(), benchmarks.empty() || res.strategy.empty() ? "" : ", updated ",
               benchmarks.c_str());
  return 0;
}
