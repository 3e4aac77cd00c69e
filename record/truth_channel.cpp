#include "record/truth_channel.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>

namespace drift::record {

using nlohmann::json;

TruthChannel::TruthChannel(const hal::TruthBoard& board, size_t ring_capacity)
    : board_(board), ring_(ring_capacity) {}

void TruthChannel::onActivate() noexcept {
  have_prev_ = board_.read(prev_);
  last_ep_ = 0;
}

void TruthChannel::onTickFromRT(uint64_t episode, uint64_t tick, int64_t k,
                                int64_t wake_ns) noexcept {
  // The step's first tick in this episode: the sample its read() saw is the copy taken after
  // the previous tick (or at activation).
  if (episode != 0 && have_prev_ && (episode != last_ep_ || k != last_k_)) {
    TruthRecord& r = rec_;
    r.episode = episode;
    r.tick = tick;
    r.k = k;
    r.wake_ns = wake_ns;
    r.sim_ticks = prev_.ticks;
    r.sim_time = prev_.sim_time;
    r.success = prev_.success;
    r.succeeded = prev_.succeeded;
    r.finger_contacts = prev_.finger_contacts;
    r.joints = std::min<uint32_t>(prev_.joints, base::kMaxJoints);
    r.cube_pos = prev_.cube_pos;
    r.cube_quat = prev_.cube_quat;
    r.q = prev_.q;
    if (!ring_.tryPush(r)) {
      ++dropped_;
      dropped_pub_.store(dropped_, std::memory_order_relaxed);  // relaxed: statistic
    }
  }
  last_ep_ = episode;
  last_k_ = k;
  // RT-safe: the board's only writer is this thread, so the read is one untorn copy.
  have_prev_ = board_.read(prev_);
}

Result<void> TruthChannel::addChannel(McapWriter& w) {
  const json num = {{"type", "number"}};
  const json integer = {{"type", "integer"}};
  const json numbers = {{"type", "array"}, {"items", num}};
  const json props = {{"tick", integer},
                      {"k", integer},
                      {"sim_ticks", integer},
                      {"sim_time", num},
                      {"success", {{"type", "boolean"}}},
                      {"succeeded", {{"type", "boolean"}}},
                      {"finger_contacts", integer},
                      {"cube_pos", numbers},
                      {"cube_quat", numbers},
                      {"q", numbers}};
  const std::string schema = json{
      {"$schema", "https://json-schema.org/draft/2020-12/schema"},
      {"title", "drift.Truth"},
      {"type", "object"},
      {"properties", props}}.dump();
  auto s = w.addSchema("drift.Truth", "jsonschema", schema);
  if (!s) {
    return makeError(s.error());
  }
  auto c = w.addChannel(s.value(), kTopicTruth, "json");
  if (!c) {
    return makeError(c.error());
  }
  channel_ = c.value();
  return {};
}

Result<uint64_t> TruthChannel::drain(McapWriter& w, uint64_t episode) {
  uint64_t n = 0;
  for (size_t left = ring_.capacity(); left > 0 && ring_.tryPop(out_); --left) {
    if (out_.episode != episode || channel_ == 0) {
      continue;
    }
    if (auto r = w.write(channel_, static_cast<uint64_t>(out_.wake_ns), truthJson(out_)); !r) {
      return makeError(r.error());
    }
    ++n;
  }
  return n;
}

std::string truthJson(const TruthRecord& r) {
  json q = json::array();
  for (uint32_t i = 0; i < r.joints; ++i) {
    q.push_back(r.q[i]);
  }
  return json{{"tick", r.tick},
              {"k", r.k},
              {"sim_ticks", r.sim_ticks},
              {"sim_time", r.sim_time},
              {"success", r.success != 0},
              {"succeeded", r.succeeded != 0},
              {"finger_contacts", r.finger_contacts},
              {"cube_pos", r.cube_pos},
              {"cube_quat", r.cube_quat},
              {"q", q}}
      .dump();
}

}  // namespace drift::record
