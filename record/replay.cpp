#include "record/replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "record/mcap_reader.hpp"
#include "record/record_schema.hpp"
#include "rt/chunk_queue.hpp"
#include "rt/executor.hpp"
#include "rt/shm_segment.hpp"
#include "rt/telemetry.hpp"

namespace drift::record {

using nlohmann::json;

namespace {

struct RecTick {
  uint64_t tick = 0;
  hal::RobotState state{};
  hal::Command cmd{};
  hal::HalStatus read = hal::HalStatus::kOk;
  hal::HalStatus write = hal::HalStatus::kOk;
  bool took_estop = false, took_reset = false, safe_stop = false;
  uint32_t clamps = 0;
  bool adopted = false;
};

struct RecChunk {
  uint64_t tick = 0;
  uint64_t seq = 0;
  bool captured = false;
  bool held_at_start = false, candidate_at_start = false;
  uint64_t epoch = 0, exec_epoch = 0;
  rt::ChunkMeta meta{};
  uint32_t rows = 0;
  std::vector<float> data;
  std::vector<uint8_t> mask;
};

// JSON null is how a non-finite double was written.
double num(const json& v) {
  return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
}

template <typename A>
void fill(A& out, const json& v, uint32_t n) {
  for (uint32_t i = 0; i < n && i < v.size(); ++i)
    out[i] = num(v[i]);
}

hal::HalStatus halStatus(const std::string& s) {
  for (auto st : {hal::HalStatus::kOk, hal::HalStatus::kNoData, hal::HalStatus::kStale,
                  hal::HalStatus::kError, hal::HalStatus::kFault}) {
    if (s == hal::toString(st)) return st;
  }
  throw std::runtime_error("unknown HAL status '" + s + "'");
}

hal::CommandMode commandMode(const std::string& s) {
  for (auto m :
       {hal::CommandMode::kPosition, hal::CommandMode::kDamp, hal::CommandMode::kDisabled}) {
    if (s == toString(m)) return m;
  }
  throw std::runtime_error("unknown command mode '" + s + "'");
}

void parseState(const json& j, uint32_t n, hal::RobotState& s) {
  s.joints = n;
  s.stamp_ns = j.at("stamp_ns").get<int64_t>();
  fill(s.position, j.at("position"), n);
  fill(s.velocity, j.at("velocity"), n);
  fill(s.effort, j.at("effort"), n);
}

void parseCommand(const json& j, uint32_t n, hal::Command& c) {
  c.joints = n;
  c.mode = commandMode(j.at("mode").get<std::string>());
  fill(c.position, j.at("position"), n);
  fill(c.velocity, j.at("velocity"), n);
  fill(c.effort, j.at("effort"), n);
  fill(c.kp, j.at("kp"), n);
  fill(c.kd, j.at("kd"), n);
}

bool same(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

bool sameCommand(const hal::Command& a, const hal::Command& b, uint32_t n) {
  if (a.mode != b.mode) return false;
  for (uint32_t j = 0; j < n; ++j) {
    if (!same(a.position[j], b.position[j]) || !same(a.velocity[j], b.velocity[j]) ||
        !same(a.effort[j], b.effort[j]) || !same(a.kp[j], b.kp[j]) || !same(a.kd[j], b.kd[j])) {
      return false;
    }
  }
  return true;
}

// Feeds the recorded states back: one recorded tick per executor tick.
class ReplayHal final : public hal::RobotHal {
 public:
  explicit ReplayHal(const hal::RobotState& initial) : state_(initial) {}
  std::string name() const override { return "replay"; }
  hal::HalCapabilities capabilities() const override { return caps_; }
  Result<void> configure() override { return {}; }
  Result<void> activate() override { return {}; }
  Result<void> deactivate() override { return {}; }
  hal::HalStatus read(hal::RobotState& s) noexcept override {
    s = state_;
    return read_;
  }
  hal::HalStatus write(const hal::Command& c) noexcept override {
    last_ = c;
    return write_;
  }
  void next(const RecTick& t) {
    state_ = t.state;
    read_ = t.read;
    write_ = t.write;
  }
  void setDamp(bool d) { caps_.damp = d; }
  const hal::Command& last() const { return last_; }

 private:
  hal::RobotState state_;
  hal::HalStatus read_ = hal::HalStatus::kOk;
  hal::HalStatus write_ = hal::HalStatus::kOk;
  hal::HalCapabilities caps_{};
  hal::Command last_{};
};

struct Recording {
  json activation;
  std::string config_text;
  std::vector<RecTick> ticks;
  std::map<uint64_t, uint64_t> missed;  // tick -> periods missed after it
  std::vector<RecChunk> chunks;
  uint32_t joints = 0;
  std::optional<rt::ExecutorSnapshot> snapshot;
};

void parseSnapshot(const json& j, uint32_t n, rt::ExecutorSnapshot& s) {
  s.tick = j.at("tick").get<uint64_t>();
  s.epoch = j.at("epoch").get<uint64_t>();
  s.mode = j.at("mode").get<uint8_t>();
  const std::string lc = j.at("lifecycle").get<std::string>();
  const std::string fault = j.at("fault").get<std::string>();
  bool lc_ok = false;
  bool fault_ok = false;
  for (uint32_t i = 0; i < 16; ++i) {
    if (!lc_ok && lc == rt::toString(static_cast<rt::Lifecycle>(i))) {
      s.lifecycle = i;
      lc_ok = true;
    }
    if (!fault_ok && fault == rt::toString(static_cast<rt::FaultCode>(i))) {
      s.fault = i;
      fault_ok = true;
    }
  }
  if (!lc_ok || !fault_ok)
    throw std::runtime_error("unknown lifecycle/fault '" + lc + "/" + fault + "'");
  s.decel_t = num(j.at("decel_t"));
  fill(s.decel_v0, j.at("decel_v0"), n);
  fill(s.filter_pos, j.at("filter_pos"), n);
  fill(s.filter_vel, j.at("filter_vel"), n);
  s.consecutive_missed = j.at("consecutive_missed").get<uint64_t>();
  s.consecutive_write_errors = j.at("consecutive_write_errors").get<uint32_t>();
  s.hal_was_stale = j.at("hal_was_stale").get<bool>();
  s.hal_damp = j.at("hal_damp").get<bool>();
  s.safe_stopped = j.at("safe_stopped").get<bool>();
  s.rejections = j.at("rejections").get<uint64_t>();
  s.rejections_logged = j.at("rejections_logged").get<uint64_t>();
  parseState(j.at("state"), n, s.state);
  parseCommand(j.at("command"), n, s.cmd);
  const json& r = j.at("reader");
  s.reader.held_seq = r.at("held_seq").get<uint64_t>();
  s.reader.candidate_seq = r.at("candidate_seq").get<uint64_t>();
  s.reader.pending = r.at("pending").get<bool>();
  s.reader.validated_rows = r.at("validated_rows").get<uint32_t>();
  s.reader.bad_bits = r.at("bad_bits").get<uint32_t>();
  s.reader.rows_per_tick = r.at("rows_per_tick").get<uint32_t>();
  s.reader.arrival_k = r.at("arrival_k").get<int64_t>();
  s.reader.late_reported_seq = r.at("late_reported_seq").get<uint64_t>();
}

Result<Recording> load(const std::string& path) {
  Recording rec;
  bool have_activation = false;
  std::string parse_error;
  auto contents = readMcap(path, [&](const McapMessageView& m) {
    if (!parse_error.empty()) return;
    try {
      const std::string& topic = m.channel->topic;
      if (topic == kTopicActivation) {
        rec.activation = json::parse(m.data);
        rec.joints = rec.activation.at("joints").get<uint32_t>();
        have_activation = true;
        return;
      }
      if (!have_activation) return;
      const uint32_t n = rec.joints;
      if (topic == kTopicTick) {
        const json j = json::parse(m.data);
        RecTick t;
        t.tick = j.at("tick").get<uint64_t>();
        parseState(j.at("state"), n, t.state);
        parseCommand(j.at("command"), n, t.cmd);
        t.read = halStatus(j.at("read").get<std::string>());
        t.write = halStatus(j.at("write").get<std::string>());
        t.took_estop = j.at("took_estop").get<bool>();
        t.took_reset = j.at("took_reset").get<bool>();
        t.safe_stop = j.at("safe_stop").get<bool>();
        t.clamps = j.at("clamps").get<uint32_t>();
        t.adopted = j.at("poll").get<std::string>() == "adopted";
        rec.ticks.push_back(t);
      } else if (topic == kTopicTiming) {
        const json j = json::parse(m.data);
        rec.missed[j.at("tick").get<uint64_t>()] = j.at("missed").get<uint64_t>();
      } else if (topic == kTopicChunk) {
        const json j = json::parse(m.data);
        RecChunk c;
        c.tick = j.at("tick").get<uint64_t>();
        c.seq = j.at("seq").get<uint64_t>();
        c.captured = j.at("captured").get<bool>();
        c.held_at_start = j.at("held_at_start").get<bool>();
        c.candidate_at_start = j.value("candidate_at_start", false);
        c.epoch = j.at("epoch").get<uint64_t>();
        c.exec_epoch = j.at("exec_epoch").get<uint64_t>();
        c.meta.start_step = j.at("start_step").get<int64_t>();
        c.meta.obs_step = j.at("obs_step").get<int64_t>();
        c.meta.prefix_len = j.at("prefix_len").get<uint32_t>();
        c.meta.exec_offset = j.at("exec_offset").get<uint32_t>();
        c.meta.source = j.at("source").get<uint32_t>();
        c.rows = j.at("rows").get<uint32_t>();
        if (c.captured) {
          for (const auto& row : j.at("data"))
            for (const auto& v : row)
              c.data.push_back(static_cast<float>(num(v)));
          for (const auto& v : j.at("mask"))
            c.mask.push_back(v.get<uint8_t>());
        }
        rec.chunks.push_back(std::move(c));
      } else if (topic == kTopicSnapshot && !rec.snapshot) {
        rt::ExecutorSnapshot snap;
        parseSnapshot(json::parse(m.data), n, snap);
        rec.snapshot = snap;
      }
    } catch (const std::exception& e) {
      parse_error = m.channel->topic + " message " + std::to_string(m.sequence) + ": " + e.what();
    }
  });
  if (!contents) return makeError(contents.error());
  if (!parse_error.empty()) return makeError("replay '" + path + "': " + parse_error);
  if (!have_activation)
    return makeError("replay '" + path + "': no " + kTopicActivation + " message");
  const auto it = contents->attachments.find("config.yaml");
  if (it == contents->attachments.end()) {
    return makeError("replay '" + path + "': no config.yaml attachment");
  }
  rec.config_text = it->second;
  if (rec.ticks.empty()) return makeError("replay '" + path + "': no ticks recorded");
  std::stable_sort(rec.ticks.begin(), rec.ticks.end(),
                   [](const RecTick& a, const RecTick& b) { return a.tick < b.tick; });
  std::stable_sort(rec.chunks.begin(), rec.chunks.end(),
                   [](const RecChunk& a, const RecChunk& b) { return a.tick < b.tick; });
  return rec;
}

}  // namespace

Result<ReplaySummary> runReplay(const ReplayOptions& opts) {
  auto loaded = load(opts.file);
  if (!loaded) return makeError(loaded.error());
  Recording& rec = loaded.value();
  const json& act = rec.activation;
  const std::string recorded_path = act.at("config_path").get<std::string>();
  auto cfg = opts.config_path.empty() ? config::parseConfig(rec.config_text, recorded_path)
                                      : config::loadConfig(opts.config_path);
  if (!cfg) return makeError("replay: config: " + cfg.error());
  const uint32_t n = rec.joints;
  if (cfg->robot.joints.size() != n) {
    return makeError("replay: the config has " + std::to_string(cfg->robot.joints.size()) +
                     " joints, the recording " + std::to_string(n));
  }
  ReplaySummary sum;
  sum.file = opts.file;
  sum.config = opts.config_path.empty() ? "recorded" : opts.config_path;
  sum.from_activation = act.at("from_activation").get<bool>();
  sum.joints = n;
  sum.max_abs_position_diff.assign(n, 0.0);
  sum.chunks_recorded = rec.chunks.size();

  // An episode started mid-run begins from the executor's recorded snapshot; one recorded from
  // activation from the activation itself (every tick replayed).
  const rt::ExecutorSnapshot* snap =
      !sum.from_activation && rec.snapshot ? &*rec.snapshot : nullptr;
  hal::RobotState initial = rec.ticks.front().state;
  if (snap != nullptr) {
    initial = snap->state;
  } else if (act.contains("state")) {
    parseState(act.at("state"), n, initial);
  }
  ReplayHal hal(initial);
  // The recorded HAL's capability decides damp vs hold; a damp command in the recording says
  // the HAL had it (the snapshot says so itself).
  hal.setDamp(snap != nullptr
                  ? snap->hal_damp
                  : std::any_of(rec.ticks.begin(), rec.ticks.end(), [](const RecTick& t) {
                      return t.cmd.mode == hal::CommandMode::kDamp;
                    }));
  auto seg = rt::ShmSegment::createAnonymous(rt::segmentSpecFor(cfg.value()));
  if (!seg) return makeError("replay: " + seg.error());
  rt::Executor exec(cfg.value(), hal, seg.value());
  auto writer = rt::ChunkWriter::attach(seg.value());
  if (!writer) return makeError("replay: " + writer.error());
  if (auto r = exec.activate(); !r) return makeError("replay: " + r.error());

  // Publishes a recorded chunk with its epoch relative to the executor's carried over.
  auto publish = [&](RecChunk& c) -> uint32_t {
    if (!c.captured || c.data.size() != static_cast<size_t>(c.rows) * n) return rt::kNoSlot;
    const uint64_t now = seg->header()->epoch.load(std::memory_order_acquire);
    const int64_t rel = static_cast<int64_t>(c.epoch) - static_cast<int64_t>(c.exec_epoch);
    const int64_t e = static_cast<int64_t>(now) + rel;
    if (e <= 0 && now != 0) return rt::kNoSlot;  // stale before the replay's first epoch
    c.meta.epoch = static_cast<uint64_t>(std::max<int64_t>(e, 0));
    const rt::PublishResult p = writer->publish(c.meta, c.data, c.rows, c.mask);
    return p.ok() ? p.slot : rt::kNoSlot;
  };

  if (!sum.from_activation && !rec.snapshot) {
    sum.snapshot_error = std::string("no ") + kTopicSnapshot +
                         " message (lost to a full ring, or an older recording)";
  }
  uint64_t first_tick = 0;  // ticks up to and including the snapshot's are not replayed
  bool skip_snapshot_tick = false;
  if (snap != nullptr) {
    sum.snapshot_tick = static_cast<int64_t>(snap->tick);
    uint32_t slots[2] = {rt::kNoSlot, rt::kNoSlot};
    const uint64_t want[2] = {snap->reader.held_seq,
                              snap->reader.pending ? snap->reader.candidate_seq : 0};
    for (int role = 0; role < 2 && sum.snapshot_error.empty(); ++role) {
      if (want[role] == 0) continue;
      auto it = std::find_if(rec.chunks.begin(), rec.chunks.end(), [&](const RecChunk& c) {
        return c.seq == want[role] && (role == 0 ? c.held_at_start : c.candidate_at_start);
      });
      if (it == rec.chunks.end()) {
        sum.snapshot_error = std::string("the ") + (role == 0 ? "held" : "candidate") +
                             " chunk seq " + std::to_string(want[role]) + " is not recorded";
      } else if ((slots[role] = publish(*it)) == rt::kNoSlot) {
        sum.snapshot_error = std::string("the ") + (role == 0 ? "held" : "candidate") +
                             " chunk seq " + std::to_string(want[role]) +
                             " was not captured consistently or cannot be republished";
      } else {
        ++sum.chunks_published;
      }
    }
    if (sum.snapshot_error.empty()) {
      if (auto r = exec.restore(*snap, slots[0], slots[1]); !r) sum.snapshot_error = r.error();
    }
    if (sum.snapshot_error.empty()) {
      sum.restored_snapshot = true;
      first_tick = snap->tick + 1;
      skip_snapshot_tick = true;
      // The loop's timing note after the snapshot's tick came after the snapshot.
      const auto m = rec.missed.find(snap->tick);
      exec.noteTimingFromRT(m == rec.missed.end() ? 0 : m->second);
    }
  }

  std::ofstream csv;
  if (!opts.out_csv.empty()) {
    csv.open(opts.out_csv);
    if (!csv) return errnoError("replay: cannot write '" + opts.out_csv + "'");
    csv << "tick,identical";
    for (uint32_t j = 0; j < n; ++j)
      csv << ",replayed_" << j;
    for (uint32_t j = 0; j < n; ++j)
      csv << ",recorded_" << j;
    csv << "\n";
    csv.precision(17);
  }

  size_t ci = 0;
  bool first = true;
  uint64_t prev_tick = 0;
  uint64_t prev_missed = 0;
  if (skip_snapshot_tick) {
    prev_tick = snap->tick;
    const auto m = rec.missed.find(snap->tick);
    prev_missed = m == rec.missed.end() ? 0 : m->second;
    first = false;
    // The chunks inspected up to the snapshot's tick are in the restored state already.
    while (ci < rec.chunks.size() && rec.chunks[ci].tick < first_tick)
      ++ci;
  }
  for (size_t i = 0; i < rec.ticks.size(); ++i) {
    const RecTick& t = rec.ticks[i];
    if (skip_snapshot_tick && t.tick < first_tick) continue;
    if (!first && t.tick != prev_tick + 1 + prev_missed) ++sum.tick_gaps;
    first = false;
    if (t.took_estop) exec.requestEstop();
    if (t.took_reset) exec.requestReset();
    if (t.safe_stop) exec.requestSafeStop();
    for (; ci < rec.chunks.size() && rec.chunks[ci].tick <= t.tick; ++ci) {
      RecChunk& c = rec.chunks[ci];
      if (c.tick < t.tick || publish(c) == rt::kNoSlot) {
        ++sum.chunks_not_replayable;
      } else {
        ++sum.chunks_published;
      }
    }
    hal.next(t);
    exec.tickFromRT(t.tick, 0, 0);
    const auto m = rec.missed.find(t.tick);
    prev_missed = m == rec.missed.end() ? 0 : m->second;
    exec.noteTimingFromRT(prev_missed);
    prev_tick = t.tick;
    const hal::Command& out = hal.last();
    const bool ok = sameCommand(out, t.cmd, n);
    ++sum.ticks;
    if (ok) {
      ++sum.identical_ticks;
    } else {
      ++sum.differing_ticks;
      if (sum.first_difference_tick < 0) sum.first_difference_tick = static_cast<int64_t>(t.tick);
    }
    for (uint32_t j = 0; j < n; ++j) {
      const double d = std::abs(out.position[j] - t.cmd.position[j]);
      if (d > sum.max_abs_position_diff[j] || std::isnan(d)) sum.max_abs_position_diff[j] = d;
    }
    if (t.adopted) ++sum.recorded_adopted;
    sum.recorded_clamps += t.clamps;
    if (csv.is_open()) {
      csv << t.tick << "," << (ok ? 1 : 0);
      for (uint32_t j = 0; j < n; ++j)
        csv << "," << out.position[j];
      for (uint32_t j = 0; j < n; ++j)
        csv << "," << t.cmd.position[j];
      csv << "\n";
    }
  }
  const rt::TelemetrySnapshot s = rt::snapshotTelemetry(seg.value());
  sum.adopted = s.adopted;
  for (uint64_t r : s.rejected)
    sum.rejected += r;
  sum.underruns = s.underruns;
  sum.faults = s.faults;
  sum.safety_clamps = s.safety_clamps;
  return sum;
}

std::string toJson(const ReplaySummary& s) {
  return json{{"file", s.file},
              {"config", s.config},
              {"from_activation", s.from_activation},
              {"restored_snapshot", s.restored_snapshot},
              {"snapshot_tick", s.snapshot_tick},
              {"snapshot_error", s.snapshot_error},
              {"joints", s.joints},
              {"ticks", s.ticks},
              {"bit_identical", s.bitIdentical()},
              {"identical_ticks", s.identical_ticks},
              {"differing_ticks", s.differing_ticks},
              {"first_difference_tick", s.first_difference_tick},
              {"max_abs_position_diff", s.max_abs_position_diff},
              {"tick_gaps", s.tick_gaps},
              {"chunks_recorded", s.chunks_recorded},
              {"chunks_published", s.chunks_published},
              {"chunks_not_replayable", s.chunks_not_replayable},
              {"replayed",
               {{"adopted", s.adopted},
                {"rejected", s.rejected},
                {"underruns", s.underruns},
                {"faults", s.faults},
                {"safety_clamps", s.safety_clamps}}},
              {"recorded", {{"adopted", s.recorded_adopted}, {"safety_clamps", s.recorded_clamps}}}}
      .dump(2);
}

}  // namespace drift::record
