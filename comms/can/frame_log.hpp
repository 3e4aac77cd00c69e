#pragma once
// FrameLog: a switchable candump-format (-L) log of CAN frames, written off the RT path.
//
// The RT thread copies each frame into a fixed-size single-producer/single-consumer ring
// (logFromRT, no allocation, no syscall); a writer thread formats and appends lines to the
// file. A full ring drops the frame and counts it rather than blocking the control loop.
// Lines look like "(12.000500) bus0 001#7FFF7FF000000000", replayable with canplayer after
// renaming the interfaces.
//
// Thread contract: open()/addInterface()/flush()/destructor from one non-RT thread;
// logFromRT() from exactly one producer thread at a time.

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "base/result.hpp"
#include "comms/can/frame.hpp"

namespace drift::comms::can {

class FrameLog {
 public:
  static Result<std::unique_ptr<FrameLog>> open(const std::string& path, size_t capacity = 16384);
  ~FrameLog();
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;

  // Registers an interface name; returns its index for logFromRT(). Call before logging.
  uint16_t addInterface(const std::string& name);

  // RT-safe: enqueue one frame; drops and counts when the ring is full.
  void logFromRT(int64_t stamp_ns, uint16_t iface, const Frame& f) noexcept;

  // Non-RT: waits until every frame logged so far is in the file and fflush()es it.
  void flush();

  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  const std::string& path() const { return path_; }

 private:
  struct Record {
    int64_t stamp_ns;
    uint16_t iface;
    Frame frame;
  };
  FrameLog(std::string path, std::FILE* file, size_t capacity);
  void writerLoop();
  size_t drainOnce();

  std::string path_;
  std::FILE* file_;
  std::vector<Record> ring_;
  std::vector<std::string> ifaces_;
  // head_: written by the producer (release) after filling a slot; read by the writer (acquire)
  // so that the slot contents are visible before it is formatted.
  alignas(64) std::atomic<uint64_t> head_{0};
  // tail_: written by the writer (release) after it finished with a slot; read by the producer
  // (acquire) before it reuses the slot.
  alignas(64) std::atomic<uint64_t> tail_{0};
  // relaxed: independent monotonic count for telemetry.
  std::atomic<uint64_t> dropped_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;  // guarded by mu_
  std::thread writer_;
};

}  // namespace drift::comms::can
