#include "vision/pipeline/vision_app.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>

#include "base/clock.hpp"
#include "rt/rt_loop.hpp"

namespace drift::vision {

namespace {

// relaxed: a flag polled by run(); the handler only stores it (lock-free, async-signal-safe).
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

bool processAlive(uint32_t pid) {
  return pid != 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
}

uint32_t ownerPid(const ObservationBoard& b) {
  return reinterpret_cast<const BoardPrefix*>(b.rawBase())->owner_pid;  // NOLINT
}

}  // namespace

void noteShutdownSignal(int sig) noexcept {
  g_signal.store(sig, std::memory_order_relaxed);
}

VisionApp::~VisionApp() {
  if (s_) disconnect("exit");
}

void VisionApp::log(const std::string& line) const {
  std::fprintf(stderr, "drift-vision: %s\n", line.c_str());
}

Result<void> VisionApp::configure(bool& nothing_to_do) {
  // The shm name override goes into the loader: policy.features' default board names follow it.
  auto cfg = config::loadConfig(opts_.config_path, config::LoadOptions{opts_.shm_name});
  if (!cfg) return makeError(cfg.error());
  cfg_ = std::move(cfg.value());
  f_ = cfg_.policy.features;
  nothing_to_do = !f_.usesBoards();
  if (nothing_to_do) return {};
  if (cfg_.cameras.empty()) return makeError(cfg_.file + ": cameras: the list is empty");
  cams_cfg_ = cfg_.cameras;
  // The geometry driftd created the board with (policy/features/board_features.cpp): a board
  // of another config (other cameras, size or joints) is refused, not written.
  obs_spec_.width = static_cast<uint32_t>(cams_cfg_.front().preprocess.width);
  obs_spec_.height = static_cast<uint32_t>(cams_cfg_.front().preprocess.height);
  obs_spec_.joints = static_cast<uint32_t>(cfg_.robot.joints.size());
  for (const auto& c : cams_cfg_)
    obs_spec_.cameras.push_back(c.name);
  log(std::to_string(cams_cfg_.size()) + " camera(s), features from '" + policy::toString(f_.kind) +
      "', boards " + f_.observation_board + " and " + f_.feature_board + " (driftd's " +
      cfg_.queue.shm_name + ")");
  return {};
}

Result<void> VisionApp::connect(int64_t now_ns) {
  auto s = std::make_unique<Session>();
  // Read-only: drift-vision only reads the robot state; it can never write the queue.
  auto seg = rt::ShmSegment::open(cfg_.queue.shm_name, false);
  if (!seg) return makeError("queue segment: " + seg.error());
  s->seg.emplace(std::move(seg.value()));
  auto obs = ObservationBoard::open(f_.observation_board, BoardAccess::kWrite, &obs_spec_);
  if (!obs) return makeError("policy.features.observation_board: " + obs.error());
  s->obs.emplace(std::move(obs.value()));
  s->owner_pid = ownerPid(*s->obs);
  if (!processAlive(s->owner_pid)) {
    return makeError(f_.observation_board + ": left by a driftd that is gone (pid " +
                     std::to_string(s->owner_pid) + ")");
  }
  if (f_.kind == policy::FeatureSourceKind::kBuiltin ||
      f_.kind == policy::FeatureSourceKind::kDds) {
    auto feat = FeatureBoard::open(f_.feature_board, BoardAccess::kWrite);
    if (!feat) return makeError("policy.features.feature_board: " + feat.error());
    s->feat.emplace(std::move(feat.value()));
  }
  s->writer = std::make_unique<ObservationWriter>(*s->obs, s->seg->state(), obs_spec_.joints);
  std::vector<int64_t> staleness;
  for (uint32_t c = 0; c < cams_cfg_.size(); ++c) {
    staleness.push_back(static_cast<int64_t>(cams_cfg_[c].max_staleness_s * 1e9));
    s->cams.push_back(std::make_unique<CameraCapture>(c, cams_cfg_[c], *s->writer));
  }
  if (f_.kind == policy::FeatureSourceKind::kBuiltin) {
    auto b = BuiltinFeatureSource::create(f_, *s->obs, *s->feat, staleness);
    if (!b) return makeError(b.error());
    s->builtin = std::move(b.value());
  } else if (f_.kind == policy::FeatureSourceKind::kDds) {
    auto b = DdsVisionBridge::create(f_, *s->obs, *s->feat, obs_spec_.cameras);
    if (!b) return makeError(b.error());
    s->dds = std::move(b.value());
  }
  for (auto& c : s->cams) {
    if (auto r = c->start(); !r)
      return makeError("camera '" + c->config().name + "': " + r.error());
  }
  if (s->builtin) {
    if (auto r = s->builtin->start(); !r) return r;
  }
  if (s->dds) {
    if (auto r = s->dds->start(); !r) return r;
  }
  s->last_beat = s->obs->heartbeatNs();
  s->beat_seen_ns = now_ns;
  s_ = std::move(s);
  ++connections_;
  log("connected to driftd (pid " + std::to_string(s_->owner_pid) + ", connection " +
      std::to_string(connections_) + ")");
  return {};
}

void VisionApp::disconnect(const std::string& why) {
  if (!s_) return;
  // Threads first (they use the mappings), then the mappings.
  if (s_->dds) s_->dds->stop();
  if (s_->builtin) s_->builtin->stop();
  for (auto& c : s_->cams)
    c->stop();
  last_session_json_ = sessionJson();
  s_.reset();
  if (why == "exit") return;
  ++disconnections_;
  log("disconnected from driftd: " + why + "; reconnecting");
}

std::string VisionApp::peerGone(int64_t now_ns) {
  if (!processAlive(s_->owner_pid)) {
    return "the boards' owner (pid " + std::to_string(s_->owner_pid) + ") exited";
  }
  const int64_t beat = s_->obs->heartbeatNs();
  // Until driftd's first beat (it is still loading models or waiting for the first tick) only
  // its liveness counts.
  if (beat == 0) return "";
  if (beat != s_->last_beat) {
    s_->last_beat = beat;
    s_->beat_seen_ns = now_ns;
    return "";
  }
  if (static_cast<double>(now_ns - s_->beat_seen_ns) > opts_.stale_heartbeat_s * 1e9) {
    return "no heartbeat on " + f_.observation_board + " for " +
           std::to_string(opts_.stale_heartbeat_s) + " s";
  }
  return "";
}

int VisionApp::run() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  const int64_t t0 = base::monotonicNs();
  int64_t next_try = t0;
  double backoff_s = 0.05;
  const timespec wait{0, 20'000'000};
  while (true) {
    int sig = sigtimedwait(&set, nullptr, &wait);
    if (sig <= 0) sig = g_signal.load(std::memory_order_relaxed);
    if (sig == SIGINT || sig == SIGTERM) {
      log(std::string("received ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") + ": stopping");
      break;
    }
    const int64_t now = base::monotonicNs();
    const double elapsed = static_cast<double>(now - t0) / 1e9;
    if (opts_.duration_s > 0.0 && elapsed >= opts_.duration_s) break;
    if (s_) {
      const std::string why = peerGone(now);
      if (!why.empty()) {
        disconnect(why);
        backoff_s = 0.05;
        next_try = now;
      }
      continue;
    }
    if (now < next_try) continue;
    if (auto r = connect(now); !r) {
      s_.reset();  // a half-built session: its threads stop in their destructors
      ++connect_failures_;
      // Log a new reason once, not every retry (driftd may simply not be started yet).
      if (r.error() != last_connect_error_) log("waiting for driftd: " + r.error());
      last_connect_error_ = r.error();
      next_try = now + static_cast<int64_t>(backoff_s * 1e9);
      backoff_s = std::min(backoff_s * 2.0, 1.0);
    } else {
      last_connect_error_.clear();
    }
  }
  const double elapsed = static_cast<double>(base::monotonicNs() - t0) / 1e9;
  disconnect("exit");
  int code = 0;
  if (!opts_.report_json.empty()) {
    if (auto r = writeReport(elapsed); !r) {
      log("error: " + r.error());
      code = 1;
    }
  }
  log("done: " + std::to_string(connections_) + " connection(s) to driftd, exit " +
      std::to_string(code));
  return code;
}

std::string VisionApp::sessionJson() const {
  if (!s_) return "null";
  std::string o = "{\"source\":\"" + std::string(policy::toString(f_.kind)) + "\",\"cameras\":[";
  for (size_t i = 0; i < s_->cams.size(); ++i) {
    if (i) o += ",";
    std::string c = s_->cams[i]->statsJson();
    // Append the pairing error of this camera's last frame to its object.
    if (!c.empty() && c.back() == '}') {
      c.pop_back();
      c += ",\"pairing_error_us\":" +
           std::to_string(s_->writer->lastPairingErrorNs(static_cast<uint32_t>(i)) / 1000) + "}";
    }
    o += c;
  }
  o += "],\"frames_without_state\":" + std::to_string(s_->writer->framesWithoutState());
  o += ",\"frames_rejected\":" + std::to_string(s_->writer->framesRejected());
  o += ",\"driftd_pid\":" + std::to_string(s_->owner_pid);
  if (s_->builtin) o += ",\"encoder\":" + s_->builtin->statsJson();
  if (s_->dds) o += ",\"dds\":" + s_->dds->statsJson();
  return o + "}";
}

Result<void> VisionApp::writeReport(double elapsed_s) const {
  std::ofstream out(opts_.report_json);
  if (!out) return errnoError("cannot write report '" + opts_.report_json + "'");
  // "vision": the last session (the one that ran until exit, or the last one driftd ended).
  out << "{\"drift_vision\":{\"config\":\"" << cfg_.file << "\",\"source\":\""
      << policy::toString(f_.kind) << "\",\"duration_s\":" << elapsed_s
      << ",\"connections\":" << connections_ << ",\"disconnections\":" << disconnections_
      << ",\"connect_failures\":" << connect_failures_ << ",\"vision\":" << last_session_json_
      << "}}\n";
  if (!out) return errnoError("cannot write report '" + opts_.report_json + "'");
  return {};
}

}  // namespace drift::vision
