#include "policy/features/board_features.hpp"

#include <cmath>

namespace drift::policy {

Result<std::unique_ptr<BoardFeatures>> BoardFeatures::create(const config::Config& cfg,
                                                             const FeatureSourceConfig& f,
                                                             int vl_dim) {
  if (!f.usesBoards()) return makeError("the vision boards serve camera feature sources only");
  // config::loadConfig() checked the list against the boards (non-empty, one size, RGB).
  const std::vector<vision::CameraConfig>* cams = &cfg.cameras;
  if (cams->empty()) return makeError(cfg.file + ": cameras: the list is empty");
  vision::ObservationBoardSpec os;
  os.width = static_cast<uint32_t>(cams->front().preprocess.width);
  os.height = static_cast<uint32_t>(cams->front().preprocess.height);
  os.joints = static_cast<uint32_t>(cfg.robot.joints.size());
  for (const auto& c : *cams) {
    if (static_cast<uint32_t>(c.preprocess.width) != os.width ||
        static_cast<uint32_t>(c.preprocess.height) != os.height) {
      return makeError(cfg.file + ": cameras: '" + c.name + "' has another preprocess size than '" +
                       cams->front().name +
                       "': the observation board holds one size for all cameras");
    }
    if (!c.preprocess.rgb) {
      return makeError(cfg.file + ": cameras: '" + c.name +
                       "': preprocess.rgb must be true (the observation board holds RGB)");
    }
    os.cameras.push_back(c.name);
  }
  vision::BoardCreateOptions bo;
  bo.mode = cfg.queue.mode;
  bo.group = cfg.queue.group;
  auto obs = vision::ObservationBoard::create(f.observation_board, os, bo);
  if (!obs) return makeError("policy.features.observation_board: " + obs.error());
  vision::FeatureBoardSpec fs;
  fs.max_tokens = f.max_tokens;
  fs.dim = static_cast<uint32_t>(vl_dim);
  auto feat = vision::FeatureBoard::create(f.feature_board, fs, bo);
  if (!feat) return makeError("policy.features.feature_board: " + feat.error());
  std::unique_ptr<BoardFeatures> p(
      new BoardFeatures(f, *cams, std::move(obs.value()), std::move(feat.value())));
  if (p->obs_.writeInstruction(f.instruction) != vision::BoardStatus::kOk) {
    return makeError("policy.features.instruction: does not fit the observation board");
  }
  return p;
}

BoardFeatures::BoardFeatures(const FeatureSourceConfig& f, std::vector<vision::CameraConfig> cams,
                             vision::ObservationBoard obs, vision::FeatureBoard feat)
    : f_(f),
      cams_cfg_(std::move(cams)),
      obs_(std::move(obs)),
      feat_(std::move(feat)),
      tokens_(static_cast<size_t>(feat_.maxTokens()) * feat_.dim()),
      is_image_(feat_.maxTokens()),
      valid_(feat_.maxTokens()) {
  for (const auto& c : cams_cfg_)
    staleness_ns_.push_back(static_cast<int64_t>(c.max_staleness_s * 1e9));
}

FeatureGate BoardFeatures::acquire(int64_t now_ns, FeatureView& out) {
  auto refuse = [this](FeatureGate g, int cam) {
    last_refusal_.store(static_cast<int>(g), std::memory_order_relaxed);
    last_refusal_camera_.store(cam, std::memory_order_relaxed);
    return g;
  };
  // 1. Every camera must be delivering: a stale frame means the scene the features describe
  //    may no longer be the robot's.
  uint64_t frame_seq[vision::kMaxCameras] = {};
  for (uint32_t c = 0; c < cams_cfg_.size(); ++c) {
    vision::ObservationMeta m;
    const vision::BoardStatus st = obs_.readLatest(c, m, {});
    if (st == vision::BoardStatus::kEmpty)
      return refuse(FeatureGate::kNoFeatures, static_cast<int>(c));
    if (st != vision::BoardStatus::kOk || now_ns - m.capture_ns > staleness_ns_[c]) {
      return refuse(FeatureGate::kStaleFrames, static_cast<int>(c));
    }
    frame_seq[c] = m.frame_seq;
  }
  // 2. The newest features (copied only when their sequence number moved).
  const uint64_t seq = feat_.latestSeq();
  if (seq == 0) return refuse(FeatureGate::kNoFeatures, -1);
  if (!have_ || seq != meta_.feature_seq) {
    vision::FeatureMeta m;
    const vision::BoardStatus st = feat_.read(m, tokens_, is_image_, valid_);
    if (st == vision::BoardStatus::kBusy || st == vision::BoardStatus::kEmpty) {
      board_busy_.fetch_add(1, std::memory_order_relaxed);
      if (!have_) return refuse(FeatureGate::kNoFeatures, -1);
    } else if (st != vision::BoardStatus::kOk) {
      (st == vision::BoardStatus::kNonFinite ? board_nonfinite_ : board_corrupt_)
          .fetch_add(1, std::memory_order_relaxed);
      have_ = false;  // never fall back to older features once the board went bad
      return refuse(FeatureGate::kRejected, -1);
    } else {
      meta_ = m;
      have_ = true;
    }
  }
  // 3. Provenance: the features must describe frames this daemon captured...
  if (meta_.obs_capture_ns > now_ns) {
    from_future_.fetch_add(1, std::memory_order_relaxed);
    return refuse(FeatureGate::kRejected, -1);
  }
  for (uint32_t c = 0; c < meta_.n_cameras && c < cams_cfg_.size(); ++c) {
    if (meta_.obs_frame_seq[c] > frame_seq[c]) {
      foreign_frames_.fetch_add(1, std::memory_order_relaxed);
      return refuse(FeatureGate::kRejected, static_cast<int>(c));
    }
  }
  // ... and be young enough: no chunk from an old observation.
  const int64_t age = now_ns - meta_.obs_capture_ns;
  last_feature_age_ns_.store(age, std::memory_order_relaxed);
  if (meta_.obs_capture_ns <= 0 || static_cast<double>(age) > f_.max_observation_age_s * 1e9) {
    return refuse(FeatureGate::kStaleFeatures, -1);
  }
  const size_t s = meta_.tokens;
  out.tokens = std::span<const float>(tokens_.data(), s * feat_.dim());
  out.is_image = std::span<const uint8_t>(is_image_.data(), s);
  out.valid = std::span<const uint8_t>(valid_.data(), s);
  out.feature_seq = meta_.feature_seq;
  out.obs_step = meta_.obs_step;
  out.obs_capture_ns = meta_.obs_capture_ns;
  out.obs_state_ns = meta_.obs_state_ns;
  out.obs_frame_seq0 = meta_.obs_frame_seq[0];
  last_refusal_.store(0, std::memory_order_relaxed);
  return FeatureGate::kOk;
}

std::string BoardFeatures::lastRefusal() const {
  const auto g = static_cast<FeatureGate>(last_refusal_.load(std::memory_order_relaxed));
  if (g == FeatureGate::kOk) return "";
  std::string s = toString(g);
  const int c = last_refusal_camera_.load(std::memory_order_relaxed);
  if (c >= 0 && static_cast<size_t>(c) < cams_cfg_.size())
    s += " (camera '" + cams_cfg_[c].name + "')";
  return s;
}

std::string BoardFeatures::statsJson() const {
  constexpr auto r = std::memory_order_relaxed;
  std::string o = "{\"source\":\"" + std::string(toString(f_.kind)) + "\",\"frame_seq\":{";
  // The newest frame of each camera as driftd sees it (the cameras' own counters are in
  // drift-vision's report).
  for (uint32_t c = 0; c < cams_cfg_.size(); ++c) {
    if (c) o += ",";
    o += "\"" + cams_cfg_[c].name + "\":" + std::to_string(obs_.latestFrameSeq(c));
  }
  o += "}";
  o += ",\"feature_seq\":" + std::to_string(feat_.latestSeq());
  o += ",\"board_corrupt\":" + std::to_string(board_corrupt_.load(r));
  o += ",\"board_nonfinite\":" + std::to_string(board_nonfinite_.load(r));
  o += ",\"board_busy\":" + std::to_string(board_busy_.load(r));
  o += ",\"from_future\":" + std::to_string(from_future_.load(r));
  o += ",\"foreign_frames\":" + std::to_string(foreign_frames_.load(r));
  o += ",\"last_feature_age_us\":" + std::to_string(last_feature_age_ns_.load(r) / 1000);
  o += ",\"observation_board\":\"" + f_.observation_board + "\",\"feature_board\":\"" +
       f_.feature_board + "\"";
  return o + "}";
}

}  // namespace drift::policy
