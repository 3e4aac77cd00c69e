#include "config/policy_builtin.hpp"

#include <cmath>

#include "config/section_parsers.hpp"

namespace drift::config {

const char* toString(GovernorPolicy p) {
  switch (p) {
    case GovernorPolicy::kHold:
      return "hold";
    case GovernorPolicy::kSlow:
      return "slow";
    case GovernorPolicy::kSync:
      return "sync";
  }
  return "?";
}

const char* toString(HandoffStrategy s) {
  switch (s) {
    case HandoffStrategy::kPrefixCopy:
      return "prefix_copy";
    case HandoffStrategy::kReplace:
      return "replace";
    case HandoffStrategy::kBlend:
      return "blend";
    case HandoffStrategy::kEnsemble:
      return "ensemble";
    case HandoffStrategy::kDropDelay:
      return "drop_delay";
    case HandoffStrategy::kSynchronous:
      return "synchronous";
  }
  return "?";
}

namespace {

void parseScene(YamlNode n, const Config& cfg, SceneConfig& s) {
  if (n.isNull()) n.fail("policy.builtin.scene is required (the goals of the simulated task)");
  YamlNode goals = n.child("goals");
  for (YamlNode g : goals.elements()) {
    auto q = g.as<std::vector<double>>();
    require(
        q.size() == cfg.robot.joints.size(), g,
        "a goal needs one position per joint (" + std::to_string(cfg.robot.joints.size()) + ")");
    for (size_t j = 0; j < q.size(); ++j) {
      const auto& jc = cfg.robot.joints[j];
      require(q[j] >= jc.position_min && q[j] <= jc.position_max, g,
              "goal position of joint '" + jc.name + "' is outside its limits");
    }
    s.goals.push_back(std::move(q));
  }
  require(!s.goals.empty(), goals, "at least one goal is required");
  s.goal_tolerance = n.getOr<double>("goal_tolerance", s.goal_tolerance);
  require(s.goal_tolerance > 0, n.childOr("goal_tolerance"), "must be > 0");
  s.goal_hold_s = n.getOr<double>("goal_hold_s", s.goal_hold_s);
  require(s.goal_hold_s >= 0, n.childOr("goal_hold_s"), "must be >= 0");
  s.task_id = n.getOr<int>("task_id", 0);
  n.finish();
}

void parseLatency(YamlNode n, const Config& cfg, LatencyInjection& l) {
  if (n.isNull()) return;
  const auto mode = n.getEnum("mode", {"none", "fixed", "uniform", "lognormal", "sim_steps"});
  l.mode = mode == "none"        ? LatencyMode::kNone
           : mode == "fixed"     ? LatencyMode::kFixed
           : mode == "uniform"   ? LatencyMode::kUniform
           : mode == "lognormal" ? LatencyMode::kLogNormal
                                 : LatencyMode::kSimSteps;
  l.steps = n.getOr<double>("steps", 0.0);
  l.min_steps = n.getOr<double>("min_steps", 0.0);
  l.max_steps = n.getOr<double>("max_steps", 0.0);
  l.median_steps = n.getOr<double>("median_steps", 0.0);
  l.sigma = n.getOr<double>("sigma", l.sigma);
  l.cap_steps = n.getOr<double>("cap_steps", l.cap_steps);
  l.seed = n.getOr<uint64_t>("seed", l.seed);
  require(l.steps >= 0 && l.min_steps >= 0 && l.max_steps >= l.min_steps && l.median_steps >= 0 &&
              l.sigma >= 0 && l.cap_steps > 0,
          n, "latency values must be >= 0 and max_steps >= min_steps");
  if (l.mode == LatencyMode::kSimSteps) {
    // The RT loop waits for the worker: only a simulated robot, whose time advances per tick,
    // may be held (docs/inference.md "Injected latency").
    require(cfg.hal.type == "sim" || cfg.hal.type == "mujoco", n.child("mode"),
            "policy.builtin.inject_latency.mode 'sim_steps' holds the RT loop until the chunk is "
            "published: an evaluation mode for hal.type sim or mujoco only, never for hal.type '" +
                cfg.hal.type + "'");
    require(l.steps == std::floor(l.steps) && l.steps <= 1000, n.childOr("steps"),
            "sim_steps needs a whole number of action steps in [0, 1000]");
  }
  n.finish();
}

void parseGovernor(YamlNode n, GovernorConfig& g) {
  if (n.isNull()) return;
  const auto p = n.getEnumOr("on_excess", {"hold", "slow", "sync"}, "hold");
  g.on_excess = p == "hold"   ? GovernorPolicy::kHold
                : p == "slow" ? GovernorPolicy::kSlow
                              : GovernorPolicy::kSync;
  g.max_offset_steps = n.getOr<int>("max_offset_steps", g.max_offset_steps);
  require(g.max_offset_steps >= -1, n.childOr("max_offset_steps"),
          "must be >= 0 (or -1: from the head's metadata)");
  g.slow_max_factor = n.getOr<double>("slow_max_factor", g.slow_max_factor);
  require(g.slow_max_factor >= 1 && g.slow_max_factor <= 64, n.childOr("slow_max_factor"),
          "must be in [1, 64]");
  n.finish();
}

void parseDelay(YamlNode n, DelayEstimatorConfig& d) {
  if (n.isNull()) return;
  const auto m = n.getEnumOr("method", {"max", "quantile", "jacobson_karels"}, "max");
  d.method = m == "max"        ? DelayMethod::kMax
             : m == "quantile" ? DelayMethod::kQuantile
                               : DelayMethod::kJacobsonKarels;
  d.window = n.getOr<uint32_t>("window", d.window);
  require(d.window >= 1 && d.window <= 4096, n.childOr("window"), "must be in [1, 4096]");
  d.quantile = n.getOr<double>("quantile", d.quantile);
  require(d.quantile > 0 && d.quantile <= 1, n.childOr("quantile"), "must be in (0, 1]");
  d.initial_steps = n.getOr<uint32_t>("initial_steps", d.initial_steps);
  d.warmup = n.getOr<uint32_t>("warmup", d.warmup);
  d.min_samples = n.getOr<uint32_t>("min_samples", d.min_samples);
  d.jk_k = n.getOr<double>("jk_k", d.jk_k);
  n.finish();
}

}  // namespace

WorkerConfig parsePolicyBuiltin(YamlNode n, const Config& cfg,
                                const FeatureSourceConfig& features) {
  WorkerConfig w;
  {
    if (!n.isMap()) n.fail("must be a map");
    w.planner = n.getEnumOr("planner", {"head", "scripted"}, "head");
    YamlNode model = n.childOr("model");
    if (w.planner == "head") {
      require(!model.isNull(), n, "planner 'head' needs a model section");
      w.weights = cfg.resolvePath(model.get<std::string>("weights"));
      w.stats = cfg.resolvePath(model.get<std::string>("stats"));
      w.embodiment = model.getOr<int>("embodiment", 0);
      w.threads = model.getOr<int>("threads", 1);
      require(w.threads >= 1 && w.threads <= 64, model.childOr("threads"), "must be in [1, 64]");
      w.head_cpus = model.getOr<std::vector<int>>("cpus", {});
      w.head_dtype = model.getEnumOr("dtype", {"f32", "bf16"}, "f32") == "bf16" ? HeadDType::kBf16
                                                                                : HeadDType::kF32;
      model.finish();
    }
    YamlNode feat = n.childOr("features");
    if (!feat.isNull()) {
      feat.fail(
          "moved to policy.features (source: sim, image_tokens, text_tokens); see "
          "docs/vision.md");
    }
    YamlNode scripted = n.childOr("scripted");
    if (!scripted.isNull()) {
      w.scripted_gain = scripted.getOr<double>("gain", w.scripted_gain);
      w.scripted_damping = scripted.getOr<double>("damping", w.scripted_damping);
      w.observation_noise = scripted.getOr<double>("observation_noise", 0.0);
      require(w.scripted_gain > 0 && w.scripted_gain < 1 && w.scripted_damping >= 0 &&
                  w.scripted_damping < 1 && w.observation_noise >= 0,
              scripted, "gain in (0, 1), damping in [0, 1), observation_noise >= 0");
      scripted.finish();
    }
    w.features = features;
    if (features.kind != FeatureSourceKind::kSim && w.planner != "head") {
      n.child("planner").fail("planner '" + w.planner +
                              "' ignores features, but policy.features.source '" +
                              toString(features.kind) + "' feeds the head (use source: sim)");
    }
    // The scene is the simulated task: the sim features encode its goal and the scripted
    // planner drives toward it. With camera features it is optional (goals are then only
    // scored, not seen by the head).
    if (w.features.kind == FeatureSourceKind::kSim || w.planner == "scripted" ||
        !n.childOr("scene").isNull()) {
      parseScene(n.childOr("scene"), cfg, w.scene);
    }
    const auto st = n.getEnumOr(
        "strategy", {"prefix_copy", "replace", "blend", "ensemble", "drop_delay", "synchronous"},
        "prefix_copy");
    w.strategy = st == "prefix_copy"  ? HandoffStrategy::kPrefixCopy
                 : st == "replace"    ? HandoffStrategy::kReplace
                 : st == "blend"      ? HandoffStrategy::kBlend
                 : st == "ensemble"   ? HandoffStrategy::kEnsemble
                 : st == "drop_delay" ? HandoffStrategy::kDropDelay
                                      : HandoffStrategy::kSynchronous;
    w.ensemble_m = n.getOr<double>("ensemble_m", w.ensemble_m);
    require(w.ensemble_m >= 0, n.childOr("ensemble_m"), "must be >= 0");
    YamlNode prefix = n.childOr("prefix");
    if (!prefix.isNull()) {
      const auto p = prefix.getEnumOr("policy", {"remaining", "delay_margin"}, "delay_margin");
      w.prefix_policy = p == "remaining" ? PrefixPolicy::kRemaining : PrefixPolicy::kDelayMargin;
      w.prefix_margin = prefix.getOr<uint32_t>("margin", w.prefix_margin);
      prefix.finish();
    }
    YamlNode trig = n.childOr("trigger");
    if (!trig.isNull()) {
      const auto m = trig.getEnumOr("mode", {"adaptive", "period"}, "adaptive");
      w.trigger = m == "adaptive" ? TriggerMode::kAdaptive : TriggerMode::kPeriod;
      w.trigger_margin = trig.getOr<uint32_t>("margin", w.trigger_margin);
      w.period_steps = trig.getOr<uint32_t>("period_steps", w.period_steps);
      require(w.period_steps >= 1, trig.childOr("period_steps"), "must be >= 1");
      trig.finish();
    }
    // synchronous: each chunk runs period_steps rows, so they must fit in one chunk.
    if (w.strategy == HandoffStrategy::kSynchronous && w.period_steps > cfg.queue.horizon) {
      (trig.isNull() || trig.childOr("period_steps").isNull() ? n.child("strategy")
                                                              : trig.child("period_steps"))
          .fail(
              "strategy 'synchronous' executes trigger.period_steps rows of a chunk: at most "
              "queue.horizon (" +
              std::to_string(cfg.queue.horizon) + ")");
    }
    parseDelay(n.childOr("delay"), w.delay);
    parseLatency(n.childOr("inject_latency"), cfg, w.latency);
    parseGovernor(n.childOr("governor"), w.governor);
    w.priority = n.getOr<int>("priority", 0);
    require(w.priority >= 0 && w.priority < cfg.rt.priority, n.childOr("priority"),
            "must be 0 (normal scheduling) or a SCHED_FIFO priority below rt.priority");
    w.cpus = n.getOr<std::vector<int>>("cpus", {});
    n.finish();
  }
  return w;
}

ExternalSourceConfig parsePolicyExternal(YamlNode n) {
  if (!n.isMap()) n.fail("must be a map (it has no keys today; see docs/queue.md)");
  n.finish();
  return {};
}

}  // namespace drift::config
