#include "comms/can/frame_log.hpp"

#include <chrono>

#include "comms/can/clock.hpp"

namespace drift::comms::can {

const Clock& monotonicClock() {
  static const MonotonicClock clock;
  return clock;
}

Result<std::unique_ptr<FrameLog>> FrameLog::open(const std::string& path, size_t capacity) {
  if (capacity < 2) return makeError("frame log '" + path + "': capacity must be >= 2");
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return errnoError("cannot open frame log '" + path + "'");
  return std::unique_ptr<FrameLog>(new FrameLog(path, f, capacity));
}

FrameLog::FrameLog(std::string path, std::FILE* file, size_t capacity)
    : path_(std::move(path)), file_(file), ring_(capacity) {
  writer_ = std::thread([this] { writerLoop(); });
}

FrameLog::~FrameLog() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  writer_.join();
  drainOnce();
  std::fclose(file_);
}

uint16_t FrameLog::addInterface(const std::string& name) {
  std::lock_guard<std::mutex> lk(mu_);
  ifaces_.push_back(name);
  return static_cast<uint16_t>(ifaces_.size() - 1);
}

void FrameLog::logFromRT(int64_t stamp_ns, uint16_t iface, const Frame& f) noexcept {
  // relaxed: head_ is written only by this producer thread.
  const uint64_t h = head_.load(std::memory_order_relaxed);
  // acquire: pairs with the writer's release store of tail_ (slot free again).
  if (h - tail_.load(std::memory_order_acquire) >= ring_.size()) {
    dropped_.fetch_add(1, std::memory_order_relaxed);  // relaxed: counter only
    return;
  }
  Record& r = ring_[h % ring_.size()];
  r.stamp_ns = stamp_ns;
  r.iface = iface;
  r.frame = f;
  // release: publishes the slot contents to the writer's acquire load of head_.
  head_.store(h + 1, std::memory_order_release);
}

size_t FrameLog::drainOnce() {
  // acquire: pairs with the producer's release store of head_.
  const uint64_t h = head_.load(std::memory_order_acquire);
  // relaxed: tail_ is written only by the writer side (this function).
  uint64_t t = tail_.load(std::memory_order_relaxed);
  char line[256];
  size_t n = 0;
  std::vector<std::string> names;
  {
    std::lock_guard<std::mutex> lk(mu_);
    names = ifaces_;
  }
  for (; t != h; ++t, ++n) {
    const Record& r = ring_[t % ring_.size()];
    const std::string_view iface =
        r.iface < names.size() ? std::string_view(names[r.iface]) : std::string_view("?");
    const size_t len = formatCandump(line, sizeof(line) - 1, r.stamp_ns, iface, r.frame);
    line[len] = '\n';
    std::fwrite(line, 1, len + 1, file_);
    // release: the slot may be reused by the producer only after it was formatted.
    tail_.store(t + 1, std::memory_order_release);
  }
  return n;
}

void FrameLog::writerLoop() {
  std::unique_lock<std::mutex> lk(mu_);
  while (!stop_) {
    cv_.wait_for(lk, std::chrono::milliseconds(5));
    lk.unlock();
    drainOnce();
    lk.lock();
  }
}

void FrameLog::flush() {
  // acquire: see every record published before this call.
  const uint64_t h = head_.load(std::memory_order_acquire);
  while (tail_.load(std::memory_order_acquire) < h) {
    cv_.notify_all();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::lock_guard<std::mutex> lk(mu_);
  std::fflush(file_);
}

}  // namespace drift::comms::can
