#include "vision/pipeline/observation_writer.hpp"

#include <algorithm>
#include <cstring>

namespace drift::vision {

void ObservationWriter::onGrabbed(uint32_t camera, int64_t /*capture_ns*/) {
  if (camera >= at_grab_.size()) return;
  Sample& s = at_grab_[camera];
  s.ok = state_.read(s.snap);
}

void ObservationWriter::onFrame(const CapturedFrame& frame) {
  if (frame.camera >= at_grab_.size()) return;
  Sample& sample = at_grab_[frame.camera];
  // The state of the capture instant (onGrabbed); a sink used without it reads it now.
  if (!sample.ok) sample.ok = state_.read(sample.snap);
  const rt::StateSnapshot& snap = sample.snap;
  const bool have_state = sample.ok;
  sample.ok = false;
  if (!have_state) {
    // No state yet (the executor has not ticked): a frame without a state it belongs to is
    // never shown to a backbone.
    no_state_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  std::span<uint8_t> back = board_.beginWrite(frame.camera);
  if (back.size() != frame.rgb.size()) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  std::memcpy(back.data(), frame.rgb.data(), back.size());
  ObservationMeta m;
  m.capture_ns = frame.capture_ns;
  m.step = snap.step;
  m.state_ns = snap.state.stamp_ns;
  m.joints = std::min<uint32_t>(joints_, snap.state.joints);
  for (uint32_t j = 0; j < m.joints; ++j)
    m.q[j] = snap.state.position[j];
  if (board_.commitWrite(frame.camera, m) == 0) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (frame.camera < pair_err_.size()) {
    const int64_t e = frame.capture_ns - snap.state.stamp_ns;
    pair_err_[frame.camera].store(e < 0 ? -e : e, std::memory_order_relaxed);
  }
}

}  // namespace drift::vision
