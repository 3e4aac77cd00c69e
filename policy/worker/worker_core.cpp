#include "policy/worker/worker_core.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace drift::policy {

// The shm governor mode of a fallback is the fallback + 1 (0 = released).
static_assert(static_cast<uint32_t>(config::GovernorPolicy::kHold) + 1 ==
              static_cast<uint32_t>(rt::GovernorMode::kHold));
static_assert(static_cast<uint32_t>(config::GovernorPolicy::kSlow) + 1 ==
              static_cast<uint32_t>(rt::GovernorMode::kSlow));
static_assert(static_cast<uint32_t>(config::GovernorPolicy::kSync) + 1 ==
              static_cast<uint32_t>(rt::GovernorMode::kSync));

PlanInput WorkerRequest::input() const {
  PlanInput in;
  in.k0 = k0;
  in.q = q;
  in.prefix = prefix;
  in.prefix_mask = prefix_mask;
  in.prefix_len = prefix_len;
  in.offset = offset;
  return in;
}

WorkerCore::WorkerCore(const WorkerConfig& w, uint32_t horizon, uint32_t dims,
                       rt::ChunkWriter& writer, bool planner_conditioned)
    : w_(w),
      h_(horizon),
      d_(dims),
      writer_(writer),
      gov_tel_(writer.segment().telemetry()->governor),
      conditioned_(planner_conditioned),
      est_(w.delay),
      view_(writer.segment(), horizon, dims),
      stitched_(static_cast<size_t>(horizon) * dims) {
  stats_.d_est.store(est_.estimate(), std::memory_order_relaxed);
  (void)setTrainedMaxOffset(-1);
}

bool WorkerCore::setTrainedMaxOffset(int steps) {
  const int bound = static_cast<int>(h_) - 1;
  const int configured = w_.governor.max_offset_steps;
  const bool known = configured >= 0 || steps >= 0;
  max_offset_ = std::min(configured >= 0 ? configured : (steps >= 0 ? steps : bound), bound);
  stats_.max_offset_steps.store(static_cast<uint32_t>(max_offset_), std::memory_order_relaxed);
  exportGovernor();
  return known;
}

void WorkerCore::noteAdoption(int64_t delay_steps) {
  est_.addSample(delay_steps);
  stats_.adoptions_seen.fetch_add(1, std::memory_order_relaxed);
  stats_.d_est.store(est_.estimate(), std::memory_order_relaxed);
}

void WorkerCore::ingestAdoptions(const rt::TelemetryBlock& t) {
  for (const rt::AdoptionEvent& e : rt::readAdoptions(t, adoption_index_)) {
    adoption_index_ = e.index;
    adopted_seen_ = std::max(adopted_seen_, e.seq);
    // The execution offset d_est estimates is k_arrival - k0, from the executor's own record
    // (delay = k_arrival - obs_step; an adoption the executor deferred to validate the chunk
    // only ran identical committed rows, docs/queue.md): k0 is the chunk's start_step, except
    // for drop_delay, which starts d rows later and is measured from its observation.
    // A governor `sync` chunk starts where it arrived, so its start says nothing of the
    // latency: its sample is the delay from the step it was planned at (its obs_step).
    const bool synced = std::find(sync_seqs_.begin(), sync_seqs_.end(), e.seq) != sync_seqs_.end();
    // A synchronous chunk starts where it arrived too.
    noteAdoption(w_.strategy == HandoffStrategy::kDropDelay ||
                         w_.strategy == HandoffStrategy::kSynchronous || synced
                     ? e.delay
                     : e.delay + e.obs_step - e.start_step);
  }
  view_.refresh(adopted_seen_);
}

void WorkerCore::syncEpoch(uint64_t epoch) {
  if (epoch == epoch_) return;
  // A reset / e-stop: nothing published before it will run again.
  epoch_ = epoch;
  view_.clear();
  history_.clear();
  last_request_k_ = -1;
}

bool WorkerCore::wantsRequest(int64_t k) const {
  if (writer_.currentEpoch() != epoch_) return true;
  // Our newest chunk is still undecided: what will run is not known yet.
  if (view_.pending()) return false;
  if (!view_.adopted().valid && !view_.candidate().valid) return true;
  // Governor `sync` and the synchronous strategy: wait for the executor to reach the end of
  // the running chunk (the robot then holds while the next one is planned).
  if (sync_ || w_.strategy == HandoffStrategy::kSynchronous) return view_.end() - k <= 0;
  if (w_.trigger == TriggerMode::kPeriod) {
    return last_request_k_ < 0 || k - last_request_k_ >= static_cast<int64_t>(w_.period_steps);
  }
  const int64_t rows_left = view_.end() - k;
  return rows_left <= static_cast<int64_t>(est_.estimate() + w_.trigger_margin);
}

int64_t WorkerCore::nextRequestStep(int64_t k) const {
  if (writer_.currentEpoch() != epoch_ || view_.pending()) return k + 1;
  if (!view_.adopted().valid && !view_.candidate().valid) return k + 1;
  int64_t at = k + 1;
  if (sync_ || w_.strategy == HandoffStrategy::kSynchronous) {
    at = view_.end();
  } else if (w_.trigger == TriggerMode::kPeriod) {
    at = last_request_k_ < 0 ? k + 1 : last_request_k_ + static_cast<int64_t>(w_.period_steps);
  } else {
    at = view_.end() - static_cast<int64_t>(est_.estimate() + w_.trigger_margin);
  }
  return std::max(at, k + 1);
}

float WorkerCore::oldRow(int64_t step, uint32_t j) const {
  // The row that will execute at `step`, or the last one that will, held (never zeros).
  const float* row = nullptr;
  return view_.willRun(step, &row) ? row[j] : 0.0f;
}

void WorkerCore::begin(int64_t k, std::span<const double> q, WorkerRequest& req) {
  syncEpoch(writer_.currentEpoch());
  view_.refresh(adopted_seen_);
  stats_.requests.fetch_add(1, std::memory_order_relaxed);
  last_request_k_ = k;
  req.k0 = k;
  req.obs_step = -1;
  req.epoch = epoch_;
  req.d_est = est_.estimate();
  req.q.assign(q.begin(), q.end());
  req.out.assign(static_cast<size_t>(h_) * d_, 0.0f);
  req.prefix_len = 0;
  req.offset = 0;
  const bool covered = view_.adopted().covers(k) || view_.candidate().covers(k);
  if (w_.strategy == HandoffStrategy::kPrefixCopy && conditioned_ && covered) {
    const int64_t rows_left = view_.end() - k;
    const int64_t want = w_.prefix_policy == PrefixPolicy::kRemaining
                             ? rows_left
                             : static_cast<int64_t>(req.d_est + w_.prefix_margin);
    req.prefix_len = static_cast<uint32_t>(std::clamp<int64_t>(want, 1, h_ - 1));
    if (req.d_est > req.prefix_len) {
      // The estimated delay outruns the prefix: never condition on an expired prefix; the
      // offset is clamped to L and the chunk may be adopted late (late_chunk policy decides).
      stats_.prefix_short.fetch_add(1, std::memory_order_relaxed);
    }
    req.offset = std::min(req.d_est, req.prefix_len);
  } else if (w_.strategy == HandoffStrategy::kPrefixCopy) {
    stats_.zero_prefix.fetch_add(1, std::memory_order_relaxed);
  }
  req.run_end = covered ? view_.end() : -1;
  req.sync = sync_;
  if (req.sync) {
    req.run_end = -1;  // nothing of the running chunk is committed: there is no prefix to expire
    // Synchronous fallback: the robot holds the running chunk's last row; plan from there
    // with offset 0 and publish the chunk from the step it arrives (complete()).
    req.prefix_len = 0;
    req.offset = 0;
  }
  req.prefix.resize(static_cast<size_t>(req.prefix_len) * d_);
  req.prefix_mask.assign(static_cast<size_t>(req.prefix_len) * d_, 1);
  for (uint32_t i = 0; i < req.prefix_len; ++i) {
    for (uint32_t j = 0; j < d_; ++j)
      req.prefix[static_cast<size_t>(i) * d_ + j] = oldRow(k + i, j);
  }
  stats_.last_prefix_len.store(req.prefix_len, std::memory_order_relaxed);
}

CompleteResult WorkerCore::complete(WorkerRequest& req) {
  CompleteResult res = completeGoverned(req);
  exportGovernor();
  return res;
}

CompleteResult WorkerCore::completeGoverned(WorkerRequest& req) {
  CompleteResult res;
  if (writer_.currentEpoch() != req.epoch) {
    stats_.discarded_epoch.fetch_add(1, std::memory_order_relaxed);
    res.discarded = true;
    return res;
  }
  // Delay governor: the delay this chunk will run with, against the trained maximum offset,
  // and against what the executor still has to run: a chunk that arrives at or after the end of
  // the running one comes after its committed prefix expired (the robot already holds).
  const int64_t k_now = writer_.currentStep();
  res.delay_steps = std::max<int64_t>(0, k_now - req.k0);
  res.rows_left = req.run_end >= 0 ? std::max<int64_t>(0, req.run_end - req.k0) : -1;
  // A synchronous chunk is planned with offset 0 from a held robot: no delay to govern.
  const bool governs = w_.strategy != HandoffStrategy::kSynchronous;
  if (governs && res.delay_steps > max_offset_) res.trigger |= rt::kGovernorTriggerDelay;
  if (governs && req.run_end >= 0 && k_now >= req.run_end) {
    res.trigger |= rt::kGovernorTriggerExpiry;
  }
  const bool excess = res.trigger != 0;
  if (excess) {
    constexpr auto r = std::memory_order_relaxed;
    if ((res.trigger & rt::kGovernorTriggerDelay) != 0)
      stats_.governor_delay_triggers.fetch_add(1, r);
    if ((res.trigger & rt::kGovernorTriggerExpiry) != 0) {
      stats_.governor_expiry_triggers.fetch_add(1, r);
    }
    stats_.governor_last_trigger.store(res.trigger, r);
    stats_.governor_last_excess_delay.store(res.delay_steps, r);
    stats_.governor_last_excess_step.store(k_now, r);
  }
  if (excess != excess_) {
    excess_ = excess;
    res.excess_began = excess;
    res.excess_ended = !excess;
    if (excess) stats_.governor_episodes.fetch_add(1, std::memory_order_relaxed);
    stats_.governor_engaged.store(excess ? 1U : 0U, std::memory_order_relaxed);
  }
  res.policy = w_.governor.on_excess;
  if (!excess) sync_ = false;
  if (excess && !req.sync) {
    res.governed = true;
    if (w_.governor.on_excess == config::GovernorPolicy::kHold) {
      // Nothing beyond what is trained: the executor holds at the end of the committed chunk.
      stats_.governor_hold.fetch_add(1, std::memory_order_relaxed);
      return res;
    }
    if (w_.governor.on_excess == config::GovernorPolicy::kSync) {
      stats_.governor_sync.fetch_add(1, std::memory_order_relaxed);
      sync_ = true;
      return res;
    }
    stats_.governor_slow.fetch_add(1, std::memory_order_relaxed);
  }
  if (req.sync) {
    res.governed = true;
    stats_.governor_sync.fetch_add(1, std::memory_order_relaxed);
  }
  rt::ChunkMeta m;
  m.start_step = req.k0;
  m.obs_step = req.obs_step >= 0 ? std::min(req.obs_step, req.k0) : req.k0;
  m.epoch = req.epoch;
  m.source = static_cast<uint32_t>(w_.strategy) + 1;
  std::copy(req.out.begin(), req.out.end(), stitched_.begin());
  if (excess && w_.governor.on_excess == config::GovernorPolicy::kSlow && !req.sync) {
    // Stretch so that the delay fits both the trained offset and the rows that were left.
    double f = static_cast<double>(res.delay_steps) / std::max(1, max_offset_);
    if (res.rows_left >= 0) {
      f = std::max(f, static_cast<double>(res.delay_steps) /
                          static_cast<double>(std::max<int64_t>(1, res.rows_left)));
    }
    res.stretch = std::clamp(f, 1.0, w_.governor.slow_max_factor);
    stretchSuffix(req, res.stretch);
  }
  // A synchronous chunk starts where it arrives: its rows were planned from the held state.
  if (req.sync) m.start_step = std::max(req.k0, writer_.currentStep() + 1);
  uint32_t n_rows = h_;
  const float* rows = stitched_.data();
  view_.refresh(adopted_seen_);
  const bool have_old = view_.adopted().valid || view_.candidate().valid;
  const int64_t old_end = view_.end();
  switch (w_.strategy) {
    case HandoffStrategy::kPrefixCopy: {
      const size_t bytes = static_cast<size_t>(req.prefix_len) * d_ * sizeof(float);
      if (std::memcmp(stitched_.data(), req.prefix.data(), bytes) != 0) {
        stats_.prefix_mismatch.fetch_add(1, std::memory_order_relaxed);
      }
      std::memcpy(stitched_.data(), req.prefix.data(), bytes);  // committed rows, bit for bit
      m.prefix_len = req.prefix_len;
      m.exec_offset = req.offset;
      break;
    }
    case HandoffStrategy::kReplace:
      break;
    case HandoffStrategy::kBlend: {
      // LeRobot-style: over the overlap, the new chunk's weight rises linearly from ~0 to ~1.
      if (!have_old) break;
      const int64_t n_ov = std::clamp<int64_t>(old_end - req.k0, 0, h_);
      for (int64_t i = 0; i < n_ov; ++i) {
        const double wn = static_cast<double>(i + 1) / static_cast<double>(n_ov + 1);
        for (uint32_t j = 0; j < d_; ++j) {
          const size_t x = static_cast<size_t>(i) * d_ + j;
          stitched_[x] =
              static_cast<float>((1.0 - wn) * static_cast<double>(oldRow(req.k0 + i, j)) +
                                 wn * static_cast<double>(stitched_[x]));
        }
      }
      break;
    }
    case HandoffStrategy::kEnsemble: {
      // ACT temporal ensembling: every prediction made for a step, weighted exp(-m * i) with
      // i = 0 for the oldest one.
      history_.push_back({req.k0, req.out});
      while (!history_.empty() && history_.front().start + static_cast<int64_t>(h_) <= req.k0) {
        history_.pop_front();
      }
      for (uint32_t i = 0; i < h_; ++i) {
        const int64_t s = req.k0 + i;
        for (uint32_t j = 0; j < d_; ++j) {
          double acc = 0.0;
          double wsum = 0.0;
          int idx = 0;
          for (const Prediction& p : history_) {
            if (s < p.start || s >= p.start + static_cast<int64_t>(h_)) continue;
            const double wgt = std::exp(-w_.ensemble_m * idx++);
            acc += wgt * static_cast<double>(p.rows[static_cast<size_t>(s - p.start) * d_ + j]);
            wsum += wgt;
          }
          stitched_[static_cast<size_t>(i) * d_ + j] = static_cast<float>(acc / wsum);
        }
      }
      break;
    }
    case HandoffStrategy::kSynchronous: {
      // The robot held since k0 (the running chunk had ended): the plan starts where the chunk
      // arrives, and only the execution horizon of it runs before the next plan.
      m.start_step = std::max(req.k0, lockstep_ ? k_now : k_now + 1);
      n_rows = std::min(w_.period_steps, h_);
      break;
    }
    case HandoffStrategy::kDropDelay: {
      // Inference-time delay compensation without conditioning: skip the rows that will
      // already be in the past when the chunk arrives.
      const uint32_t drop = std::min(req.d_est, h_ - 1);
      rows = stitched_.data() + static_cast<size_t>(drop) * d_;
      n_rows = h_ - drop;
      m.start_step = req.k0 + drop;
      break;
    }
  }
  const rt::PublishResult pr = writer_.publish(
      m, std::span<const float>(rows, static_cast<size_t>(n_rows) * d_), n_rows, {});
  res.reason = pr.reason;
  res.start_step = m.start_step;
  if (!pr.ok()) {
    stats_.publish_rejected.fetch_add(1, std::memory_order_relaxed);
    return res;
  }
  last_seq_ = pr.seq;
  if (req.sync) {
    sync_seqs_[sync_next_] = pr.seq;
    sync_next_ = (sync_next_ + 1) % sync_seqs_.size();
  }
  view_.notePublished(pr.seq, m.start_step, n_rows);
  stats_.published.fetch_add(1, std::memory_order_relaxed);
  res.published = true;
  return res;
}

void WorkerCore::stretchSuffix(const WorkerRequest& req, double factor) {
  // Rows after the committed prefix, time-stretched by `factor` around row L: row L + i takes
  // the planned motion at L + i / factor (linear between planned rows), so the robot covers
  // the plan 1/factor as fast. The committed rows and row L itself are unchanged.
  const uint32_t L = req.prefix_len;
  for (uint32_t i = L; i < h_; ++i) {
    const double src = static_cast<double>(L) + static_cast<double>(i - L) / factor;
    const auto a = std::min(static_cast<uint32_t>(src), h_ - 1);
    const uint32_t b = std::min(a + 1, h_ - 1);
    const double t = src - static_cast<double>(a);
    for (uint32_t j = 0; j < d_; ++j) {
      const double va = req.out[static_cast<size_t>(a) * d_ + j];
      const double vb = req.out[static_cast<size_t>(b) * d_ + j];
      stitched_[static_cast<size_t>(i) * d_ + j] = static_cast<float>(va + t * (vb - va));
    }
  }
}

void WorkerCore::exportGovernor() {
  constexpr auto r = std::memory_order_relaxed;  // relaxed: single-writer statistics
  rt::GovernorTelemetry& g = gov_tel_;
  const auto fallback = static_cast<uint32_t>(w_.governor.on_excess) + 1;  // rt::GovernorMode
  g.configured.store(1, r);
  g.on_excess.store(fallback, r);
  g.mode.store(stats_.governor_engaged.load(r) != 0 ? fallback : 0U, r);
  g.max_offset_steps.store(static_cast<uint32_t>(max_offset_), r);
  g.d_est.store(est_.estimate(), r);
  g.last_trigger.store(stats_.governor_last_trigger.load(r), r);
  g.last_excess_delay.store(stats_.governor_last_excess_delay.load(r), r);
  g.last_excess_step.store(stats_.governor_last_excess_step.load(r), r);
  g.episodes.store(stats_.governor_episodes.load(r), r);
  g.hold.store(stats_.governor_hold.load(r), r);
  g.slow.store(stats_.governor_slow.load(r), r);
  g.sync.store(stats_.governor_sync.load(r), r);
  g.delay_triggers.store(stats_.governor_delay_triggers.load(r), r);
  g.expiry_triggers.store(stats_.governor_expiry_triggers.load(r), r);
}

}  // namespace drift::policy
