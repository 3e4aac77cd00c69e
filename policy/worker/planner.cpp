#include "policy/worker/planner.hpp"

#include <algorithm>

namespace drift::policy {

Result<std::unique_ptr<ChunkPlanner>> makePlanner(const WorkerConfig& w,
                                                  const config::Config& cfg) {
  if (w.planner == "scripted") {
    return std::unique_ptr<ChunkPlanner>(std::make_unique<ScriptedPlanner>(
        w, cfg.queue.horizon, cfg.queue.dims, scriptedMaxStep(cfg)));
  }
  auto h = HeadPlanner::create(w, cfg);
  if (!h) return makeError(h.error());
  return std::unique_ptr<ChunkPlanner>(std::move(h.value()));
}

std::vector<double> scriptedMaxStep(const config::Config& cfg) {
  std::vector<double> s;
  for (const auto& j : cfg.robot.joints)
    s.push_back(j.velocity_max / cfg.rates.action_hz);
  return s;
}

ScriptedPlanner::ScriptedPlanner(const WorkerConfig& w, uint32_t horizon, uint32_t dims,
                                 std::vector<double> max_step)
    : max_step_(std::move(max_step)),
      gain_(w.scripted_gain),
      damping_(w.scripted_damping),
      noise_(w.observation_noise),
      h_(horizon),
      d_(dims),
      rng_(w.latency.seed * 7919 + 17) {}

std::string ScriptedPlanner::plan(const PlanInput& in, SimScene& scene, std::span<float> out) {
  if (out.size() != static_cast<size_t>(h_) * d_) return "output buffer has the wrong size";
  const auto& g = scene.goal();
  std::normal_distribution<double> noise(0.0, noise_);
  const uint32_t L = in.prefix_len;
  std::copy(in.prefix.begin(), in.prefix.begin() + static_cast<ptrdiff_t>(L) * d_, out.begin());
  for (uint32_t j = 0; j < d_; ++j) {
    // Continue from the end of the committed prefix (or the measured state), with its slope.
    double x = L > 0 ? static_cast<double>(out[(L - 1) * d_ + j]) : in.q[j];
    double v = L > 1 ? static_cast<double>(out[(L - 1) * d_ + j] - out[(L - 2) * d_ + j]) : 0.0;
    const double goal = g[j] + (noise_ > 0 ? noise(rng_) : 0.0);
    for (uint32_t i = L; i < h_; ++i) {
      v = (1.0 - damping_) * v + gain_ * (goal - x);
      // A reference policy moves no faster than the joint can: the executor refuses rows that
      // step beyond the velocity limit (executor.reject_velocity_factor).
      if (j < max_step_.size()) v = std::clamp(v, -max_step_[j], max_step_[j]);
      x += v;
      out[static_cast<size_t>(i) * d_ + j] = static_cast<float>(x);
    }
  }
  return {};
}

Result<std::unique_ptr<HeadPlanner>> HeadPlanner::create(const WorkerConfig& w,
                                                         const config::Config& cfg) {
  HeadLoadOptions o;
  o.weights_path = w.weights;
  o.stats_path = w.stats;
  o.embodiment_id = w.embodiment;
  o.threads = w.threads;
  o.cpus = w.head_cpus;
  o.dtype = w.head_dtype == config::HeadDType::kBf16 ? WeightType::kBf16 : WeightType::kF32;
  o.max_vl_tokens = w.maxVlTokens();
  auto head = DrifOvHead::load(o);
  if (!head) return makeError("policy.builtin.model: " + head.error());
  const HeadDims& d = head->dims();
  const auto joints = static_cast<int>(cfg.robot.joints.size());
  if (d.action_dim != joints || d.state_dim != joints) {
    return makeError("policy.builtin.model: the head's action_dim (" +
                     std::to_string(d.action_dim) + ") and state_dim (" +
                     std::to_string(d.state_dim) + ") must equal the joint count (" +
                     std::to_string(joints) + ") for the sim embodiment");
  }
  if (d.horizon != static_cast<int>(cfg.queue.horizon)) {
    return makeError("policy.builtin.model: the head's horizon (" + std::to_string(d.horizon) +
                     ") must equal queue.horizon (" + std::to_string(cfg.queue.horizon) + ")");
  }
  return std::unique_ptr<HeadPlanner>(new HeadPlanner(std::move(head.value()), w, cfg.queue.dims));
}

HeadPlanner::HeadPlanner(DrifOvHead head, const WorkerConfig& w, uint32_t dims)
    : head_(std::move(head)),
      image_tokens_(w.features.image_tokens),
      text_tokens_(w.features.text_tokens),
      d_(dims),
      tokens_(static_cast<size_t>(image_tokens_ + text_tokens_) * head_.dims().vl_dim),
      is_image_(static_cast<size_t>(image_tokens_ + text_tokens_)),
      valid_(static_cast<size_t>(image_tokens_ + text_tokens_)),
      state_(dims) {}

std::string HeadPlanner::plan(const PlanInput& in, SimScene& scene, std::span<float> out) {
  HeadRequest r;
  if (in.features != nullptr) {
    const FeatureView& f = *in.features;
    if (f.feature_seq == 0) return "features without a sequence number";
    r.vl_tokens = f.tokens;
    r.is_image = f.is_image;
    r.token_valid = f.valid;
    r.feature_seq = f.feature_seq;
  } else {
    if (scene.featureSeq() != last_feature_seq_) {
      encodeSimFeatures(scene.goal(), scene.taskId(), image_tokens_, text_tokens_,
                        head_.dims().vl_dim, tokens_, is_image_, valid_);
    }
    r.vl_tokens = tokens_;
    r.is_image = is_image_;
    r.token_valid = valid_;
    r.feature_seq = scene.featureSeq();
  }
  last_feature_seq_ = r.feature_seq;
  for (uint32_t j = 0; j < d_; ++j)
    state_[j] = static_cast<float>(in.q[j]);
  r.state = state_;
  r.prefix = in.prefix.first(static_cast<size_t>(in.prefix_len) * d_);
  r.prefix_mask = in.prefix_mask.first(static_cast<size_t>(in.prefix_len) * d_);
  r.prefix_len = static_cast<int>(in.prefix_len);
  r.offset = static_cast<int>(in.offset);
  const HeadStatus s = head_.predict(r, out);
  last_nonfinite_ = s == HeadStatus::kNonFiniteInput || s == HeadStatus::kNonFiniteTokens;
  if (s != HeadStatus::kOk) return headStatusMessage(s);
  return {};
}

}  // namespace drift::policy
