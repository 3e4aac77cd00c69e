#include "vision/sensors/camera.hpp"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <system_error>

#include "base/clock.hpp"

namespace drift::vision {

const char* toString(CaptureState s) {
  switch (s) {
    case CaptureState::kStopped:
      return "stopped";
    case CaptureState::kRunning:
      return "running";
    case CaptureState::kReopening:
      return "reopening";
  }
  return "?";
}

namespace {

using base::monotonicNs;

std::string jsonEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size() + 2);
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out;
}

constexpr auto kRelaxed = std::memory_order_relaxed;

}  // namespace

CameraCapture::CameraCapture(uint32_t camera, CameraConfig cfg, FrameSink& sink)
    : CameraCapture(camera, cfg, makeFrameSource(cfg), sink) {}

CameraCapture::CameraCapture(uint32_t camera, CameraConfig cfg, std::unique_ptr<FrameSource> source,
                             FrameSink& sink)
    : camera_(camera),
      cfg_(std::move(cfg)),
      source_(std::move(source)),
      sink_(sink),
      pre_(cfg_.preprocess),
      rgb_(pre_.rgbBytes()) {}

CameraCapture::~CameraCapture() {
  stop();
}

Result<void> CameraCapture::start() {
  if (thread_.joinable()) return makeError("camera '" + cfg_.name + "': already started");
  if (!source_) return makeError("camera '" + cfg_.name + "': no frame source");
  {
    std::lock_guard lk(wake_mutex_);
    stop_requested_ = false;
  }
  state_.store(CaptureState::kReopening, kRelaxed);  // until the first open succeeds
  try {
    thread_ = std::thread([this] { run(); });
  } catch (const std::system_error& e) {
    state_.store(CaptureState::kStopped, kRelaxed);
    return makeError("camera '" + cfg_.name + "': cannot start the capture thread: " + e.what());
  }
  return {};
}

void CameraCapture::stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lk(wake_mutex_);
    stop_requested_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

bool CameraCapture::waitUntil(int64_t deadline_ns) {
  // libstdc++'s steady_clock is CLOCK_MONOTONIC, so this is an absolute monotonic deadline.
  const std::chrono::steady_clock::time_point tp{std::chrono::nanoseconds(deadline_ns)};
  std::unique_lock lk(wake_mutex_);
  wake_.wait_until(lk, tp, [this] { return stop_requested_; });
  return !stop_requested_;
}

void CameraCapture::setError(const std::string& e) {
  std::lock_guard lk(text_mutex_);
  last_error_ = e;
}

void CameraCapture::fault(const std::string& why) {
  setError(why);
  faulted_ = true;
  state_.store(CaptureState::kReopening, kRelaxed);
  const auto wait_ns = static_cast<int64_t>(backoff_s_ * 1e9);
  backoff_s_ = std::min(backoff_s_ * 2.0, cfg_.reopen.max_backoff_s);
  waitUntil(monotonicNs() + wait_ns);
}

void CameraCapture::run() {
  const std::string tname = ("cam-" + cfg_.name).substr(0, 15);
  pthread_setname_np(pthread_self(), tname.c_str());
  backoff_s_ = cfg_.reopen.initial_backoff_s;
  bool is_open = false;
  uint64_t frames_since_open = 0;
  int64_t period_ns = 0;
  int64_t next_ns = monotonicNs();
  std::string desc;
  for (;;) {
    {
      std::lock_guard lk(wake_mutex_);
      if (stop_requested_) break;
    }
    if (!is_open) {
      Result<void> r;
      try {
        r = source_->open();
      } catch (const std::exception& e) {
        r = makeError("camera '" + cfg_.name + "': open: " + e.what());
      }
      if (!r) {
        open_failures_.fetch_add(1, kRelaxed);
        fault(r.error());
        continue;
      }
      if (faulted_) reopens_.fetch_add(1, kRelaxed);
      faulted_ = false;
      is_open = true;
      frames_since_open = 0;
      desc = source_->describe();
      {
        std::lock_guard lk(text_mutex_);
        source_desc_ = desc;
      }
      state_.store(CaptureState::kRunning, kRelaxed);
      const double fps = source_->paceFps();
      period_ns = fps > 0 ? static_cast<int64_t>(1e9 / fps) : 0;
      // next_ns is kept: a loop restart stays on the schedule (the first frame of the new
      // pass comes one period after the last one); after a backoff it is in the past and
      // the first frame comes at once.
    }
    if (period_ns > 0) {
      // Absolute deadlines: the rate does not drift with decode time. Woken more than a
      // period late (a stall), the schedule restarts one period from now: one late frame,
      // never a burst of the missed ones.
      if (!waitUntil(next_ns)) break;
      next_ns += period_ns;
      const int64_t now = monotonicNs();
      if (next_ns < now) next_ns = now + period_ns;
    }
    GrabStatus st = GrabStatus::kError;
    std::string err;
    try {
      st = source_->grab(bgr_);
    } catch (const std::exception& e) {
      err = e.what();
    }
    const int64_t t = monotonicNs();
    if (st == GrabStatus::kOk) {
      sink_.onGrabbed(camera_, t);
      try {
        pre_.toRgb(bgr_, rgb_);
      } catch (const std::exception& e) {
        grab_errors_.fetch_add(1, kRelaxed);
        setError(std::string("preprocess: ") + e.what());
        continue;  // the next grab is paced (or blocks on the device): no spin
      }
      ++frames_since_open;
      backoff_s_ = cfg_.reopen.initial_backoff_s;  // reset only once frames flow again
      CapturedFrame f;
      f.camera = camera_;
      f.frame_seq = ++seq_;
      f.capture_ns = t;
      f.rgb = rgb_;
      f.width = pre_.width();
      f.height = pre_.height();
      sink_.onFrame(f);
      source_w_.store(bgr_.cols, kRelaxed);
      source_h_.store(bgr_.rows, kRelaxed);
      last_capture_ns_.store(t, kRelaxed);
      frames_.fetch_add(1, kRelaxed);
      continue;
    }
    source_->close();
    is_open = false;
    if (st == GrabStatus::kEnd) {
      file_ends_.fetch_add(1, kRelaxed);
      // Loop: reopen at once, unless the file gave nothing since it was opened (then an
      // immediate reopen would spin; back off like any fault).
      if (cfg_.source.loop && frames_since_open > 0) continue;
      fault(frames_since_open == 0 ? "file ended without a frame: " + desc
                                   : "file ended (loop: false): " + desc);
    } else {
      grab_errors_.fetch_add(1, kRelaxed);
      fault("grab failed" + (err.empty() ? std::string() : ": " + err) + ": " + desc);
    }
  }
  if (is_open) source_->close();
  state_.store(CaptureState::kStopped, kRelaxed);
}

CaptureStats CameraCapture::stats() const {
  CaptureStats s;
  s.frames = frames_.load(kRelaxed);
  s.grab_errors = grab_errors_.load(kRelaxed);
  s.file_ends = file_ends_.load(kRelaxed);
  s.reopens = reopens_.load(kRelaxed);
  s.open_failures = open_failures_.load(kRelaxed);
  s.last_capture_ns = last_capture_ns_.load(kRelaxed);
  s.source_width = source_w_.load(kRelaxed);
  s.source_height = source_h_.load(kRelaxed);
  s.state = state_.load(kRelaxed);
  std::lock_guard lk(text_mutex_);
  s.last_error = last_error_;
  s.source = source_desc_;
  return s;
}

std::string CameraCapture::statsJson() const {
  const CaptureStats s = stats();
  char buf[320];
  std::snprintf(
      buf, sizeof buf,
      "\"frames\":%llu,\"grab_errors\":%llu,\"file_ends\":%llu,\"reopens\":%llu,"
      "\"open_failures\":%llu,\"last_capture_ns\":%lld,\"source_width\":%d,"
      "\"source_height\":%d",
      static_cast<unsigned long long>(s.frames), static_cast<unsigned long long>(s.grab_errors),
      static_cast<unsigned long long>(s.file_ends), static_cast<unsigned long long>(s.reopens),
      static_cast<unsigned long long>(s.open_failures), static_cast<long long>(s.last_capture_ns),
      s.source_width, s.source_height);
  return "{\"name\":\"" + jsonEscape(cfg_.name) + "\",\"state\":\"" + toString(s.state) + "\"," +
         buf + ",\"source\":\"" + jsonEscape(s.source) + "\",\"last_error\":\"" +
         jsonEscape(s.last_error) + "\"}";
}

}  // namespace drift::vision
