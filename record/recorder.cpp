#include "record/recorder.hpp"

#include <unistd.h>

#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "base/clock.hpp"
#include "record/camera_recorder.hpp"
#include "record/record_schema.hpp"
#include "rt/executor.hpp"

namespace drift::record {

namespace fs = std::filesystem;

namespace {

// Single-writer statistic: plain load + store (observers only read).
inline void bump(std::atomic<uint64_t>& c, uint64_t by = 1) {
  c.store(c.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

}  // namespace

Recorder::Recorder(const config::Config& cfg, rt::ShmSegment& seg)
    : rc_(cfg.recording),
      config_path_(cfg.file),
      joints_(static_cast<uint32_t>(cfg.robot.joints.size())),
      motor_hz_(cfg.rates.motorHz()),
      ticks_per_step_(cfg.rates.ticks_per_step),
      seg_(seg),
      ticks_(cfg.recording.ring_ticks),
      chunks_(cfg.recording.ring_chunks),
      snapshots_(4) {}

Result<std::unique_ptr<Recorder>> Recorder::create(const config::Config& cfg, rt::ShmSegment& seg) {
  std::unique_ptr<Recorder> r(new Recorder(cfg, seg));
  std::ifstream in(cfg.file, std::ios::binary);
  if (!in) return errnoError("recording: cannot read the config file '" + cfg.file + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  r->config_text_ = ss.str();
  std::error_code ec;
  fs::create_directories(cfg.recording.dir, ec);
  if (ec) {
    return makeError("recording.dir '" + cfg.recording.dir + "': cannot create: " + ec.message());
  }
  const std::string name = statusShmName(cfg.queue.shm_name);
  auto m = base::ShmMapping::create(
      name, sizeof(RecorderStatusBlock), base::ShmCreateOptions{cfg.queue.mode, cfg.queue.group},
      "recorder status '" + name + "'", [](const std::string&) -> Result<void> {
        // A block left by a driftd that died holds only statistics: replace it (the queue
        // segment's own check already refused a live driftd of the same name).
        return {};
      });
  if (!m) return makeError(m.error());
  r->status_map_ = std::move(m.value());
  r->block_ = new (r->status_map_.base()) RecorderStatusBlock{};
  r->block_->magic = kRecorderStatusMagic;
  r->block_->version = kRecorderStatusVersion;
  r->block_->dir_bytes.store(r->dirBytes(), std::memory_order_relaxed);
  r->thread_ = std::thread([p = r.get()] { p->writerLoop(); });
  return r;
}

void Recorder::setCameraBoard(const std::string& shm_name) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!rc_.cameras_enabled || shm_name.empty()) return;
  cameras_ = std::make_unique<CameraRecorder>(shm_name, rc_);
}

void Recorder::setProvenanceSource(ProvenanceSource src) {
  std::lock_guard<std::mutex> lock(mu_);
  provenance_ = std::move(src);
}

Recorder::~Recorder() {
  (void)stop("driftd stopping");
  stop_thread_.store(true, std::memory_order_relaxed);
  if (thread_.joinable()) thread_.join();
}

uint64_t Recorder::dirBytes() const {
  uint64_t sum = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(rc_.dir, ec)) {
    if (e.path().extension() == ".mcap" && e.is_regular_file(ec)) sum += e.file_size(ec);
  }
  return sum;
}

// ---------------------------------------------------------------- RT side

void Recorder::captureFromRT(uint32_t slot, uint64_t seq, const rt::TickView& v, uint64_t ep,
                             Role role) noexcept {
  ChunkCapture& c = capture_;
  c.episode = ep;
  c.tick = v.tick;
  c.k = v.k;
  c.wake_ns = v.wake_ns;
  c.exec_epoch = v.epoch;
  c.slot = slot;
  c.held_at_start = role == Role::kHeld ? 1 : 0;
  c.candidate_at_start = role == Role::kCandidate ? 1 : 0;
  c.captured = 0;
  c.seq = seq;
  if (slot < seg_.capacity()) {
    const rt::SlotHeader* s = seg_.slot(slot);
    // acquire: pairs with the writer's release of the even generation (payload visible).
    const uint64_t g0 = s->generation.load(std::memory_order_acquire);
    c.epoch = s->epoch;
    c.start_step = s->start_step;
    c.obs_step = s->obs_step;
    c.rows = s->rows;
    c.dims = s->dims;
    c.prefix_len = s->prefix_len;
    c.exec_offset = s->exec_offset;
    c.created_ns = s->created_ns;
    c.source = s->source;
    const uint64_t n = static_cast<uint64_t>(c.rows) * c.dims;
    const bool fits = c.dims == seg_.dims() && c.dims <= config::kMaxJoints &&
                      c.rows <= seg_.horizon() && n <= kCaptureValues;
    if (fits) {
      std::memcpy(c.data.data(), seg_.slotRows(slot), n * sizeof(float));
      std::memcpy(c.mask.data(), seg_.slotMask(slot), c.dims);
    }
    // Seqlock check, as the reader's: the rows copied are the rows the writer released.
    std::atomic_thread_fence(std::memory_order_acquire);
    const uint64_t g1 = s->generation.load(std::memory_order_relaxed);
    c.captured = fits && g0 == g1 && (g0 & 1U) == 0 && s->seq == seq ? 1 : 0;
  }
  if (c.captured == 0) {
    ++uncaptured_;
    rt_uncaptured_.store(uncaptured_, std::memory_order_relaxed);  // relaxed: statistic
  }
  if (!chunks_.tryPush(c)) {
    ++drops_chunks_;
    rt_drops_chunks_.store(drops_chunks_, std::memory_order_relaxed);  // relaxed: statistic
  }
}

void Recorder::startEpisodeFromRT(const rt::TickView& v, uint64_t ep, bool inspected) noexcept {
  // The executor's state after this tick, and the chunks it names: the held one (hazard[0]
  // protects its slot) and the inspected candidate (hazard[1]). A chunk first inspected on this
  // very tick is captured once, in its role.
  SnapshotRecord& sr = snapshot_;
  sr.episode = ep;
  sr.k = v.k;
  sr.wake_ns = v.wake_ns;
  sr.joints = std::min(joints_, config::kMaxJoints);
  const bool have = v.executor != nullptr;
  if (have) v.executor->snapshotFromRT(sr.s);
  const rt::ReaderSnapshot& rs = sr.s.reader;
  const uint64_t iseq = v.seen_latest >> 8;
  const auto islot = static_cast<uint32_t>(v.seen_latest & 0xFFU);
  if (have && rs.held_seq != 0 && !(inspected && iseq == rs.held_seq)) {
    captureFromRT(rs.held_slot, rs.held_seq, v, ep, Role::kHeld);
  } else if (!have && v.current != nullptr && v.current->valid() && !inspected) {
    captureFromRT(v.current->slot, v.current->seq, v, ep, Role::kHeld);
  }
  if (have && rs.pending && rs.candidate_seq != 0 && !(inspected && iseq == rs.candidate_seq)) {
    captureFromRT(rs.candidate_slot, rs.candidate_seq, v, ep, Role::kCandidate);
  }
  if (inspected) {
    const Role role = !have                                    ? Role::kInspected
                      : iseq == rs.held_seq                    ? Role::kHeld
                      : rs.pending && iseq == rs.candidate_seq ? Role::kCandidate
                                                               : Role::kInspected;
    captureFromRT(islot, iseq, v, ep, role);
  }
  if (have && !snapshots_.tryPush(sr)) {
    ++drops_snapshots_;
    rt_drops_snapshots_.store(drops_snapshots_, std::memory_order_relaxed);  // relaxed: statistic
  }
}

void Recorder::onTickFromRT(const rt::TickView& v) noexcept {
  const uint64_t ep = episode_.load(std::memory_order_acquire);
  rt_seen_.store(ep, std::memory_order_release);
  if (truth_) truth_->onTickFromRT(ep, v.tick, v.k, v.wake_ns);
  if (ep == 0) {
    last_latest_ = v.seen_latest;
    last_ep_ = 0;
    return;
  }
  const bool inspected = v.seen_latest != last_latest_ && v.seen_latest != 0;
  if (ep != last_ep_) {
    startEpisodeFromRT(v, ep, inspected);
    last_ep_ = ep;
  } else if (inspected) {
    captureFromRT(static_cast<uint32_t>(v.seen_latest & 0xFFU), v.seen_latest >> 8, v, ep,
                  Role::kInspected);
  }
  last_latest_ = v.seen_latest;
  TickRecord& r = tick_rec_;
  r.episode = ep;
  r.kind = 0;
  r.tick = v.tick;
  r.k = v.k;
  r.deadline_ns = v.deadline_ns;
  r.wake_ns = v.wake_ns;
  r.missed = 0;
  r.epoch = v.epoch;
  r.read_status = static_cast<uint8_t>(v.read_status);
  r.write_status = static_cast<uint8_t>(v.write_status);
  r.lifecycle = static_cast<uint8_t>(v.lifecycle);
  r.fault = static_cast<uint8_t>(v.fault);
  r.clamps = v.clamps;
  r.clamp_limits = v.clamp_limits;
  r.took_estop = v.took_estop ? 1 : 0;
  r.took_reset = v.took_reset ? 1 : 0;
  r.saw_safe_stop = v.saw_safe_stop ? 1 : 0;
  const bool held = v.current != nullptr && v.current->valid();
  r.current_seq = held ? v.current->seq : 0;
  r.prefix_len = held ? v.current->prefix_len : 0;
  r.exec_offset = held ? v.current->exec_offset : 0;
  const rt::PollResult& p = *v.poll;
  r.poll_event = static_cast<uint8_t>(p.event);
  r.poll_reason = static_cast<uint8_t>(p.reason);
  r.late = p.late ? 1 : 0;
  r.delay = p.delay;
  r.poll_seq = p.event == rt::PollResult::Event::kAdopted && held ? v.current->seq : p.seq;
  r.superseded_seq = p.superseded_seq;
  r.has_seam = p.has_seam ? 1 : 0;
  r.seam_pos = p.seam_pos;
  r.seam_slope = p.seam_slope;
  const hal::RobotState& s = *v.state;
  const hal::Command& c = *v.cmd;
  const uint32_t n = std::min(joints_, config::kMaxJoints);
  r.joints = n;
  r.stamp_ns = s.stamp_ns;
  r.cmd_mode = static_cast<uint8_t>(c.mode);
  for (uint32_t j = 0; j < n; ++j) {
    r.position[j] = s.position[j];
    r.velocity[j] = s.velocity[j];
    r.effort[j] = s.effort[j];
    r.cmd_position[j] = c.position[j];
    r.cmd_velocity[j] = c.velocity[j];
    r.cmd_effort[j] = c.effort[j];
    r.kp[j] = c.kp[j];
    r.kd[j] = c.kd[j];
  }
  if (!ticks_.tryPush(r)) {
    ++drops_ticks_;
    rt_drops_ticks_.store(drops_ticks_, std::memory_order_relaxed);  // relaxed: statistic
  }
}

void Recorder::onTimingFromRT(uint64_t tick, uint64_t missed) noexcept {
  if (missed == 0 || last_ep_ == 0) return;
  TickRecord& r = tick_rec_;
  r.episode = last_ep_;
  r.kind = 1;
  r.tick = tick;
  r.missed = missed;
  if (!ticks_.tryPush(r)) {
    ++drops_ticks_;
    rt_drops_ticks_.store(drops_ticks_, std::memory_order_relaxed);  // relaxed: statistic
  }
}

// ---------------------------------------------------------------- writer side

void Recorder::attachTruth(const hal::TruthBoard& board) {
  std::lock_guard<std::mutex> lock(mu_);  // the writer thread drains truth_ under mu_
  // One sample per step: a tick ring's worth of steps and more (a record is ~0.6 KB), so the
  // truth channel never drops before the tick records do.
  truth_ = std::make_unique<TruthChannel>(
      board, std::max<size_t>(256, rc_.ring_ticks / std::max<uint32_t>(1, ticks_per_step_) + 64));
}

void Recorder::onActivate(const hal::RobotState& state, const hal::Command& hold, uint64_t epoch) {
  if (truth_) truth_->onActivate();
  {
    std::lock_guard<std::mutex> lock(mu_);
    activation_state_ = state;
    activation_hold_ = hold;
    activation_epoch_ = epoch;
  }
  if (rc_.autostart) {
    if (auto r = start("recording.autostart"); !r) {
      // Counted and kept in the status block; the run goes on without a recording.
      (void)r;
    }
  }
}

Result<std::string> Recorder::start(const std::string& why) {
  std::lock_guard<std::mutex> lock(mu_);
  if (file_) {
    bump(block_->refused);
    const std::string e = "an episode is already being recorded (" + file_->path() + ")";
    writeText(*block_, file_->path(), e);
    return makeError("recording: " + e);
  }
  if (auto r = openLocked(why); !r) {
    bump(block_->refused);
    writeText(*block_, "", r.error());
    return makeError(r.error());
  }
  return file_->path();
}

Result<void> Recorder::openLocked(const std::string& why) {
  const uint64_t used = dirBytes();
  block_->dir_bytes.store(used, std::memory_order_relaxed);
  if (used + rc_.max_file_bytes > rc_.max_dir_bytes) {
    return makeError("recording: refused: " + rc_.dir + " holds " + std::to_string(used) +
                     " bytes of recordings; another episode of up to recording.max_file_bytes (" +
                     std::to_string(rc_.max_file_bytes) + ") would pass recording.max_dir_bytes (" +
                     std::to_string(rc_.max_dir_bytes) + ")");
  }
  const uint64_t ep = next_episode_++;
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
  const std::string path = rc_.dir + "/episode-" + stamp + "-" + std::to_string(::getpid()) + "-" +
                           std::to_string(ep) + ".mcap";
  McapOptions mo;
  mo.compression = rc_.compression == "zstd" ? "zstd" : "";
  mo.chunk_bytes = rc_.chunk_bytes;
  auto w = McapWriter::open(path, mo);
  if (!w) return makeError("recording: " + w.error());
  file_.emplace(std::move(w.value()));
  auto channels = addChannels(*file_);
  if (!channels) {
    file_.reset();
    return makeError("recording: " + channels.error());
  }
  const Channels& ch = channels.value();
  ch_tick_ = ch.tick;
  ch_timing_ = ch.timing;
  ch_chunk_ = ch.chunk;
  ch_chunk_event_ = ch.chunk_event;
  ch_event_ = ch.event;
  ch_activation_ = ch.activation;
  ch_snapshot_ = ch.snapshot;
  ch_provenance_ = ch.provenance;
  last_provenance_seq_ = 0;
  if (cameras_) cameras_->beginEpisode();
  if (truth_) {
    if (auto tr = truth_->addChannel(*file_); !tr) {
      file_.reset();
      return makeError("recording: " + tr.error());
    }
  }
  // The RT thread has not recorded a tick yet when this episode starts at activation.
  const bool from_activation =
      activation_state_.has_value() && seg_.telemetry()->ticks.load(std::memory_order_relaxed) == 0;
  const auto t = static_cast<uint64_t>(base::monotonicNs());
  Result<void> r = file_->addAttachment("config.yaml", "application/yaml", config_text_, t);
  if (r) {
    r = file_->write(
        ch_activation_, t,
        activationJson(config_path_, from_activation, activation_state_, activation_hold_,
                       activation_epoch_, joints_, motor_hz_, ticks_per_step_, why));
  }
  if (!r) {
    file_.reset();
    std::error_code ec;
    fs::remove(path, ec);
    return makeError("recording: " + r.error());
  }
  bump(block_->messages);  // the activation message
  have_prev_ = false;
  open_episode_ = ep;
  bump(block_->episodes_started);
  block_->file_bytes.store(file_->bytesSoFar(), std::memory_order_relaxed);
  writeText(*block_, path, "");
  block_->episode.store(ep, std::memory_order_release);  // release: the counters above first
  // release: the open file (and everything above) before the RT thread records into it.
  episode_.store(ep, std::memory_order_release);
  return {};
}

Result<std::string> Recorder::stop(const std::string& why) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!file_) return makeError("recording: no episode is being recorded");
  const uint64_t ep = open_episode_;
  episode_.store(0, std::memory_order_release);  // release: pairs with the RT acquire
  // Wait (bounded) for the RT thread to see it: no record of `ep` is pushed after that.
  // A loop that stopped ticking (shutdown) never will: 5 ms without a tick ends the wait.
  const int64_t until = base::monotonicNs() + 200'000'000;
  // relaxed: a progress counter only.
  uint64_t ticks = seg_.telemetry()->ticks.load(std::memory_order_relaxed);
  int64_t still_since = base::monotonicNs();
  // acquire: pairs with the RT thread's release of the value it acted on.
  while (rt_seen_.load(std::memory_order_acquire) == ep) {
    ::usleep(500);
    const int64_t now = base::monotonicNs();
    const uint64_t t = seg_.telemetry()->ticks.load(std::memory_order_relaxed);
    if (t != ticks) {
      ticks = t;
      still_since = now;
    } else if (now - still_since > 5'000'000) {
      break;
    }
    if (now > until) break;
  }
  const std::string path = file_->path();
  drainLocked();
  finishLocked(why);
  return path;
}

void Recorder::failLocked(const std::string& what) {
  bump(block_->write_errors);
  episode_.store(0, std::memory_order_release);  // release: pairs with the RT acquire
  const std::string path = file_->path();
  file_.reset();  // closes what it can
  open_episode_ = 0;
  writeText(*block_, path, "recording: episode ended by an I/O error: " + what);
  block_->episode.store(0, std::memory_order_release);  // release: the counters above first
}

void Recorder::finishLocked(const std::string& why, const std::string& note) {
  if (!file_) return;
  const auto t = static_cast<uint64_t>(base::monotonicNs());
  Result<void> r = file_->write(ch_event_, t, eventJson("recording_stop", 0, 0, why));
  if (r) bump(block_->messages);
  if (r) r = file_->close();
  const std::string path = file_->path();
  const uint64_t bytes = file_->bytesSoFar();
  file_.reset();
  open_episode_ = 0;
  episode_.store(0, std::memory_order_release);  // release: pairs with the RT acquire
  block_->file_bytes.store(bytes, std::memory_order_relaxed);
  block_->dir_bytes.store(dirBytes(), std::memory_order_relaxed);
  if (!r) {
    bump(block_->write_errors);
    writeText(*block_, path, r.error());
  } else {
    bump(block_->episodes_finished);
    writeText(*block_, path, note);
  }
  // Last: an observer that sees the episode over also sees its counters and text.
  block_->episode.store(0, std::memory_order_release);  // release: the counters above first
}

bool Recorder::truncateIfFullLocked() {
  // Projected: with the indexes and the summary close() adds, the file stays within the bound
  // (give or take the last record's compression).
  if (!file_ || file_->projectedBytes() < rc_.max_file_bytes) return false;
  bump(block_->truncated);
  finishLocked("recording.max_file_bytes (" + std::to_string(rc_.max_file_bytes) +
                   ") reached: episode truncated",
               "episode truncated at recording.max_file_bytes");
  return true;
}

void Recorder::drainLocked() {
  // Truth samples lost to a full ring count as dropped tick records.
  block_->dropped_ticks.store(
      rt_drops_ticks_.load(std::memory_order_relaxed) + (truth_ ? truth_->dropped() : 0),
      std::memory_order_relaxed);  // relaxed: statistics
  block_->dropped_chunks.store(rt_drops_chunks_.load(std::memory_order_relaxed),
                               std::memory_order_relaxed);
  block_->uncaptured_chunks.store(rt_uncaptured_.load(std::memory_order_relaxed),
                                  std::memory_order_relaxed);
  block_->dropped_snapshots.store(rt_drops_snapshots_.load(std::memory_order_relaxed),
                                  std::memory_order_relaxed);
  ChunkCapture* c = &drain_capture_;
  TickRecord* t = &drain_tick_;
  SnapshotRecord* sr = &drain_snapshot_;
  for (size_t n = snapshots_.capacity(); n > 0 && snapshots_.tryPop(*sr); --n) {
    if (!file_ || sr->episode != open_episode_) continue;
    const auto lt = static_cast<uint64_t>(sr->wake_ns);
    if (auto r = file_->write(ch_snapshot_, lt, snapshotJson(*sr)); !r)
      return failLocked(r.error());
    bump(block_->snapshots);
    bump(block_->messages);
  }
  // Chunks first: a chunk is pushed before the tick record of the tick that inspected it.
  // At most one ring's worth per call, and the size checked per record: a producer that keeps
  // the ring busy can neither hold the writer here nor carry the file past max_file_bytes.
  for (size_t n = chunks_.capacity(); n > 0 && chunks_.tryPop(*c); --n) {
    if (truncateIfFullLocked()) return;
    if (!file_ || c->episode != open_episode_) continue;
    if (auto r = file_->write(ch_chunk_, static_cast<uint64_t>(c->wake_ns), chunkJson(*c)); !r) {
      return failLocked(r.error());
    }
    bump(block_->chunks);
    bump(block_->messages);
  }
  for (size_t n = ticks_.capacity(); n > 0 && ticks_.tryPop(*t); --n) {
    if (truncateIfFullLocked()) return;
    if (!file_ || t->episode != open_episode_) continue;
    const auto lt = static_cast<uint64_t>(t->wake_ns);
    if (t->kind == 1) {
      if (auto r = file_->write(ch_timing_, lt, timingJson(*t)); !r) return failLocked(r.error());
      bump(block_->messages);
      continue;
    }
    if (auto r = file_->write(ch_tick_, lt, tickJson(*t)); !r) return failLocked(r.error());
    bump(block_->ticks);
    bump(block_->messages);
    if (t->poll_event == static_cast<uint8_t>(rt::PollResult::Event::kAdopted) ||
        t->poll_event == static_cast<uint8_t>(rt::PollResult::Event::kRejected) ||
        t->superseded_seq != 0) {
      if (auto r = file_->write(ch_chunk_event_, lt, chunkEventJson(*t)); !r) {
        return failLocked(r.error());
      }
      bump(block_->messages);
    }
    if (have_prev_ && (t->lifecycle != prev_lifecycle_ || t->fault != prev_fault_)) {
      if (auto r = file_->write(ch_event_, lt, lifecycleJson(*t, prev_lifecycle_, prev_fault_));
          !r) {
        return failLocked(r.error());
      }
      bump(block_->messages);
    }
    prev_lifecycle_ = t->lifecycle;
    prev_fault_ = t->fault;
    have_prev_ = true;
  }
  if (file_ && !drainExtrasLocked()) return;
  if (truth_ && file_) {
    auto n = truth_->drain(*file_, open_episode_);
    if (!n) return failLocked(n.error());
    bump(block_->messages, n.value());
  }
  if (file_) {
    block_->file_bytes.store(file_->bytesSoFar(), std::memory_order_relaxed);
    (void)truncateIfFullLocked();
  }
}

bool Recorder::drainExtrasLocked() {
  if (provenance_) {
    // The producer's ring holds its last chunks: on an episode's first pass that includes the
    // chunk held when it started; after that only the new ones are written.
    for (const ChunkProvenance& p : provenance_()) {
      if (p.chunk_seq <= last_provenance_seq_) continue;
      if (truncateIfFullLocked()) return false;
      const auto lt = static_cast<uint64_t>(p.publish_ns);
      if (auto r = file_->write(ch_provenance_, lt, provenanceJson(p)); !r) {
        failLocked(r.error());
        return false;
      }
      last_provenance_seq_ = p.chunk_seq;
      bump(block_->provenance);
      bump(block_->messages);
    }
  }
  if (cameras_) {
    if (truncateIfFullLocked()) return false;
    const uint64_t before = cameras_->counters().frames;
    if (auto r = cameras_->poll(*file_, base::monotonicNs()); !r) {
      failLocked(r.error());
      return false;
    }
    const CameraCounters& cc = cameras_->counters();
    bump(block_->messages, cc.frames - before);
    block_->frames.store(cc.frames, std::memory_order_relaxed);  // relaxed: statistics
    block_->frame_bytes.store(cc.bytes, std::memory_order_relaxed);
    block_->dropped_frames.store(cc.dropped, std::memory_order_relaxed);
    block_->skipped_frames.store(cc.skipped, std::memory_order_relaxed);
  }
  return true;
}

void Recorder::writerLoop() {
  while (!stop_thread_.load(std::memory_order_relaxed)) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      drainLocked();
    }
    ::usleep(2000);
  }
}

}  // namespace drift::record
