#include "hal/mujoco/renderer.hpp"

#include <pthread.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <utility>

#include "base/clock.hpp"
#include "base/seqlock.hpp"
#include "hal/mujoco/offscreen.hpp"

namespace drift::hal {

namespace {

constexpr size_t kHeader = 3;  // tick, stamp_ns, due mask (bit patterns in double slots)

void putBits(double* slot, uint64_t v) noexcept {
  std::memcpy(slot, &v, sizeof v);
}
uint64_t getBits(const double* slot) noexcept {
  uint64_t v;
  std::memcpy(&v, slot, sizeof v);
  return v;
}

}  // namespace

MujocoRenderer::MujocoRenderer(const mjModel* m, config::MujocoHalConfig cfg, uint32_t joints,
                               double period_s, uint32_t ticks_per_step)
    : model_(m),
      cfg_(std::move(cfg)),
      joints_(joints),
      ticks_per_step_(ticks_per_step),
      nq_(m->nq),
      snap_len_(kHeader + joints + static_cast<size_t>(m->nq)),
      staging_(snap_len_, 0.0),
      snap_words_(std::make_unique<std::atomic<uint64_t>[]>(snap_len_)) {
  for (const auto& c : cfg_.cameras) {
    // Frame instants on the tick grid: 1 kHz and 10 fps give one frame every 100 ticks.
    const double ticks = std::round(1.0 / (c.fps * period_s));
    frame_ticks_.push_back(ticks < 1.0 ? 1 : static_cast<uint64_t>(ticks));
  }
  next_tick_.assign(cfg_.cameras.size(), 0);
}

Result<std::unique_ptr<MujocoRenderer>> MujocoRenderer::create(const mjModel* m,
                                                               const config::MujocoHalConfig& cfg,
                                                               uint32_t joints, double period_s,
                                                               uint32_t ticks_per_step) {
  for (const auto& c : cfg.cameras) {
    if (mj_name2id(m, mjOBJ_CAMERA, c.name.c_str()) < 0) {
      return makeError("hal.mujoco.cameras: '" + cfg.model + "' has no camera '" + c.name + "'");
    }
  }
  if (cfg.cameras.front().width > static_cast<uint32_t>(m->vis.global.offwidth) ||
      cfg.cameras.front().height > static_cast<uint32_t>(m->vis.global.offheight)) {
    return makeError("hal.mujoco.cameras: the frame size exceeds the offscreen buffer of '" +
                     cfg.model + "' (<visual><global offwidth/offheight>)");
  }
  return std::unique_ptr<MujocoRenderer>(
      new MujocoRenderer(m, cfg, joints, period_s, ticks_per_step));
}

MujocoRenderer::~MujocoRenderer() {
  stop();
}

Result<void> MujocoRenderer::start() {
  if (thread_.joinable()) return {};
  if (!board_) {
    vision::ObservationBoardSpec spec;
    for (const auto& c : cfg_.cameras)
      spec.cameras.push_back(c.name);
    spec.width = cfg_.cameras.front().width;
    spec.height = cfg_.cameras.front().height;
    spec.joints = joints_;
    // driftd's vision wiring creates the board when the builtin policy reads it; otherwise the
    // HAL creates it for the external readers (backbones, recorders).
    auto b =
        vision::ObservationBoard::open(cfg_.observation_board, vision::BoardAccess::kWrite, &spec);
    if (!b) b = vision::ObservationBoard::create(cfg_.observation_board, spec);
    if (!b) return makeError("hal.mujoco.observation_board: " + b.error());
    board_.emplace(std::move(b.value()));
  }
  stop_.store(false, std::memory_order_release);
  ready_.store(0, std::memory_order_relaxed);
  thread_ = std::thread([this] { run(); });
  // acquire: pairs with the render thread's release of ready_ (setup_error_ written before).
  while (ready_.load(std::memory_order_acquire) == 0)
    ::usleep(1000);
  if (ready_.load(std::memory_order_acquire) < 0) {
    thread_.join();
    return makeError(setup_error_);
  }
  return {};
}

void MujocoRenderer::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void MujocoRenderer::postFromRT(const mjData* d, uint64_t tick, const double* q) noexcept {
  uint64_t due = 0;
  for (size_t c = 0; c < next_tick_.size(); ++c) {
    if (tick >= next_tick_[c]) {
      due |= uint64_t{1} << c;
      next_tick_[c] = tick + frame_ticks_[c];
    }
  }
  if (due == 0) return;
  const uint64_t g = snap_gen_.load(std::memory_order_relaxed);
  // relaxed: a statistic; a frame instant overwritten before the render thread took it.
  if (g != 0 && taken_gen_.load(std::memory_order_relaxed) != g) {
    dropped_.fetch_add(static_cast<uint64_t>(__builtin_popcountll(due)), std::memory_order_relaxed);
  }
  double* s = staging_.data();
  putBits(s, tick);
  putBits(s + 1, static_cast<uint64_t>(base::monotonicNs()));
  putBits(s + 2, due);
  std::memcpy(s + kHeader, q, sizeof(double) * joints_);
  std::memcpy(s + kHeader + joints_, d->qpos, sizeof(double) * static_cast<size_t>(nq_));
  const uint64_t odd = base::nextOdd(g);
  // relaxed: this thread is the only writer; the release word stores below order it.
  snap_gen_.store(odd, std::memory_order_relaxed);
  base::storeWords(snap_words_.get(), s, sizeof(double) * snap_len_);
  // release: a render thread acquiring this even value sees the whole snapshot.
  snap_gen_.store(odd + 1, std::memory_order_release);
}

bool MujocoRenderer::takeSnapshot(std::vector<double>& out, uint64_t& seq) const noexcept {
  for (int a = 0; a < 64; ++a) {
    // acquire: pairs with postFromRT's final release store.
    const uint64_t g1 = snap_gen_.load(std::memory_order_acquire);
    if (g1 == 0 || g1 == seq) return false;
    if ((g1 & 1U) != 0) continue;
    base::loadWords(out.data(), snap_words_.get(), sizeof(double) * snap_len_);
    // acquire: any word of a newer snapshot makes its odd generation visible here.
    if (snap_gen_.load(std::memory_order_acquire) == g1) {
      seq = g1;
      return true;
    }
  }
  return false;
}

void MujocoRenderer::run() {
  pthread_setname_np(pthread_self(), "drift-mjrender");
  auto egl = EglContext::create();
  std::unique_ptr<FrameRenderer> fr;
  if (egl) {
    auto r = FrameRenderer::create(model_, cfg_.cameras.front().width, cfg_.cameras.front().height);
    if (r) {
      fr = std::move(r.value());
    } else {
      setup_error_ = r.error();
    }
  } else {
    setup_error_ = egl.error();
  }
  std::vector<int> cam_ids;
  for (const auto& c : cfg_.cameras) {
    if (!fr) break;
    auto id = fr->cameraId(c.name);
    if (!id) {
      setup_error_ = id.error();
      fr.reset();
      break;
    }
    cam_ids.push_back(id.value());
  }
  if (!fr) {
    fr.reset();
    // release: setup_error_ is written.
    ready_.store(-1, std::memory_order_release);
    return;
  }
  // release: the renderer exists; start() returns.
  ready_.store(1, std::memory_order_release);
  std::vector<double> snap(snap_len_);
  uint64_t seq = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    if (!takeSnapshot(snap, seq)) {
      ::usleep(500);
      continue;
    }
    // relaxed: read by postFromRT for the drop statistic only.
    taken_gen_.store(seq, std::memory_order_relaxed);
    const uint64_t tick = getBits(snap.data());
    const auto stamp = static_cast<int64_t>(getBits(snap.data() + 1));
    const uint64_t due = getBits(snap.data() + 2);
    for (size_t c = 0; c < cam_ids.size(); ++c) {
      if ((due & (uint64_t{1} << c)) == 0) continue;
      const int64_t t0 = base::monotonicNs();
      const auto cam = static_cast<uint32_t>(c);
      fr->render(cam_ids[c], snap.data() + kHeader + joints_, board_->beginWrite(cam));
      vision::ObservationMeta meta;
      meta.capture_ns = stamp;
      meta.state_ns = stamp;
      // The HAL counts its own ticks; with no missed deadline this is the executor's step.
      meta.step = static_cast<int64_t>(tick / ticks_per_step_);
      meta.joints = joints_;
      std::memcpy(meta.q.data(), snap.data() + kHeader, sizeof(double) * joints_);
      board_->commitWrite(cam, meta);
      // relaxed: statistics.
      render_ns_.fetch_add(static_cast<uint64_t>(base::monotonicNs() - t0),
                           std::memory_order_relaxed);
      frames_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  fr.reset();  // the GL objects go before the context
}

MujocoRenderStats MujocoRenderer::stats() const {
  MujocoRenderStats s;
  // relaxed: statistics.
  s.frames = frames_.load(std::memory_order_relaxed);
  s.dropped = dropped_.load(std::memory_order_relaxed);
  const uint64_t ns = render_ns_.load(std::memory_order_relaxed);
  s.mean_render_ms =
      s.frames > 0 ? static_cast<double>(ns) / 1e6 / static_cast<double>(s.frames) : 0.0;
  return s;
}

}  // namespace drift::hal
