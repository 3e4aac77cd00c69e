// Keep-alive from the end of bring-up to the executor's first write().
//
// Between activate() and the first tick the daemon starts its RT thread, locks memory, maps the
// shared memory ... (7-17 ms usually, 71 ms seen on a loaded machine). MIT firmware goes limp
// when no command arrives for about 25 ms, a CiA 402 drive may fault on missing RPDOs. So a
// non-RT thread re-sends each motor's zero-stiffness frame of the end of bring-up every
// hal.can.keepalive_ms: MIT kp = kd = 0 at the measured position (no torque whatever the
// position), CiA 402 the enabled controlword with target = the measured position (what bring-up
// sent last), and one SYNC per bus with drives.
//
// Hand-off (bus_owner_, can_hal.hpp): the keep-alive thread sends only inside a round it
// entered by CAS free -> keep-alive and left by a release store; the RT thread's first write()
// takes the buses by CAS free -> rt (acquire), which fails only while a round is in flight (a
// few frames, microseconds): that write() then sends nothing and the next one tries again, so
// the RT thread never waits. Both never send at the same time, so there is no overlap of frames,
// the sockets, the frame log and the event ring keep a single producer, and after the hand-off
// the RT thread's frames follow the last keep-alive round on the wire. Until the hand-off
// read() reports the state measured at the end of bring-up and does not touch the buses; the
// first write() drains them before its first command, so that command is checked against fresh
// replies (plausibility, max_position_step).
#include <algorithm>
#include <chrono>

#include "comms/can/mit_codec.hpp"
#include "hal/can/can_hal.hpp"

namespace drift::hal {

namespace cc = comms::can;
namespace mit = comms::can::mit;
namespace cia = comms::can::cia402;

void CanHal::startKeepAlive() {
  keepalive_frames_.clear();
  // An idle hook means the test drives the clock and the in-process bus from its own thread: a
  // thread sending behind it would make those tests depend on scheduling.
  if (can_.keepalive_s <= 0.0 || idle_) {
    bus_owner_.store(kBusRt, std::memory_order_relaxed);  // relaxed: no other thread runs yet
    rt_has_buses_ = true;
    return;
  }
  for (size_t b = 0; b < buses_.size(); ++b) {
    const auto bi = static_cast<uint8_t>(b);
    bool sync = false;
    for (uint16_t mi : buses_[b].motors) {
      const Motor& m = motors_[mi];
      const CanMotorConfig& c = *m.cfg;
      cc::Frame f;
      if (c.protocol == CanProtocol::kMit) {
        const mit::Command keep{m.q * c.direction * c.gear_ratio + c.zero_offset, 0, 0, 0, 0};
        if (mit::packCommand(c.id, keep, c.range, f)) keepalive_frames_.push_back({bi, f});
        continue;
      }
      const uint16_t cw = cia::nextControlword(m.drive, true, m.last_cw);
      keepalive_frames_.push_back(
          {bi, cia::packRpdo1(static_cast<uint8_t>(c.id), {cw, m.position_counts})});
      sync = true;
    }
    if (sync) keepalive_frames_.push_back({bi, cia::syncFrame()});
  }
  rt_has_buses_ = false;
  keepalive_stop_.store(false, std::memory_order_relaxed);  // relaxed: the thread starts below
  bus_owner_.store(kBusFree, std::memory_order_relaxed);    // relaxed: thread creation orders it
  keepalive_ = std::thread([this] { keepAliveLoop(); });
}

void CanHal::stopKeepAlive() {
  if (keepalive_.joinable()) {
    keepalive_stop_.store(true, std::memory_order_relaxed);  // relaxed: join() orders the rest
    keepalive_.join();
  }
  bus_owner_.store(kBusRt, std::memory_order_relaxed);  // relaxed: the only thread left
  rt_has_buses_ = true;
}

void CanHal::keepAliveLoop() {
  const auto period = static_cast<int64_t>(can_.keepalive_s * 1e9);
  int64_t next = clock_.nowNs() + period;  // bring-up's last frames went out just now
  while (!keepalive_stop_.load(std::memory_order_relaxed)) {
    const int64_t now = clock_.nowNs();
    if (now < next) {
      std::this_thread::sleep_for(std::chrono::nanoseconds(next - now));
      continue;
    }
    uint8_t expected = kBusFree;
    // acquire: orders this round after the owner's set-up (and trivially our own last round).
    if (!bus_owner_.compare_exchange_strong(expected, kBusKeepAlive, std::memory_order_acquire,
                                            std::memory_order_relaxed)) {
      return;  // the RT thread took the buses: its first write() went out or is going out
    }
    for (const KeepAliveFrame& k : keepalive_frames_) {
      sendFrame(buses_[k.bus], k.bus, k.frame, now);
      bumpCounter(counters_.keepalive_frames);
    }
    // release: the RT thread's acquire CAS sees this round's socket, frame-log, event-ring and
    // counter writes before it sends its own frames.
    bus_owner_.store(kBusFree, std::memory_order_release);
    next += period;
    if (next <= now) next = now + period;  // starved: no burst of late rounds
  }
}

bool CanHal::takeBusesFromKeepAlive() noexcept {  // RT-safe
  uint8_t expected = kBusFree;
  // acquire: pairs with the release that ended the keep-alive thread's last round.
  return bus_owner_.compare_exchange_strong(expected, kBusRt, std::memory_order_acquire,
                                            std::memory_order_relaxed) ||
         expected == kBusRt;
}

}  // namespace drift::hal
