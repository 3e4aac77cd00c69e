// drift-ddsbackbone: a stand-in remote vision-language backbone over Cyclone DDS, and an
// example for writing a real one (docs/dds.md "Features over DDS").
//
//   drift-ddsbackbone [--domain N] [--cyclonedds-config FILE] [--prefix P] [--dim D]
//                     [--tokens T] [--cameras C] [--count N] [--delay-ms MS] [--duration S]
//
// Serve mode (default): subscribes <prefix>/observation, and whenever it holds a new frame of
// each of the C lowest camera ids, computes the features of backbone_features.hpp and
// publishes them on <prefix>/features, echoing the frames' frame_seq (camera order) and the
// capture_ns, step and state_ns of the oldest of them exactly as received. Stops
// after N feature frames (--count), S seconds (--duration) or SIGINT/SIGTERM.
//
//   drift-ddsbackbone --bench N [--width W] [--height H] [--bench-json FILE] ...
//
// Bench mode plays the robot PC instead, against a backbone started separately: publishes N
// frames one at a time through VisionObservationPublisher and measures, for each, capture →
// feature delivered by VisionFeatureSubscriber (CLOCK_MONOTONIC of this process).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "base/clock.hpp"
#include "comms/dds/participant.hpp"
#include "comms/dds/vision_topics.hpp"
#include "drift_vision.h"
#include "tools/dds_backbone/backbone_features.hpp"

namespace {

namespace dds = drift::comms::dds;

using drift::base::monotonicNs;

std::atomic<bool> g_stop{false};  // relaxed: set by a signal handler, polled by the loops

void onSignal(int) {
  g_stop.store(true, std::memory_order_relaxed);
}

struct Options {
  uint32_t domain = 0;
  std::string cyclone_config;  // empty: CYCLONEDDS_URI
  std::string prefix = dds::kVisionDefaultPrefix;
  uint32_t dim = 64;
  uint32_t tokens = 17;
  uint32_t cameras = 1;
  uint64_t count = 0;  // 0: no limit
  uint32_t delay_ms = 0;
  double duration_s = 0.0;  // 0: no limit
  uint32_t bench = 0;       // > 0: bench mode with this many frames
  uint32_t width = 224;
  uint32_t height = 224;
  std::string bench_json;
};

int usage(const char* why) {
  std::fprintf(stderr,
               "drift-ddsbackbone: %s\nusage: drift-ddsbackbone [--domain N] "
               "[--cyclonedds-config FILE] [--prefix P] [--dim D] [--tokens T] [--cameras C] "
               "[--count N] [--delay-ms MS] [--duration S]\n"
               "       drift-ddsbackbone --bench N [--width W] [--height H] [--bench-json FILE] "
               "[--domain N] [--cyclonedds-config FILE] [--prefix P] [--dim D] [--tokens T]\n",
               why);
  return 2;
}

// The newest frame of one camera, copied out of the DDS loan.
struct Frame {
  uint64_t frame_seq = 0;
  int64_t capture_ns = 0;
  int64_t step = 0;
  int64_t state_ns = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> rgb;
  std::string robot;
  std::string instruction;
};

int serve(const Options& o, dds::Participant& part) {
  const dds::VisionTopicNames names = dds::visionTopicNames(o.prefix);
  auto obs_topic = part.topic(&drift_msg_ObservationFrame_desc, names.observation);
  auto feat_topic = part.topic(&drift_msg_FeatureFrame_desc, names.features);
  if (!obs_topic || !feat_topic) {
    std::fprintf(stderr, "drift-ddsbackbone: %s%s\n", obs_topic ? "" : obs_topic.error().c_str(),
                 feat_topic ? "" : feat_topic.error().c_str());
    return 1;
  }
  auto reader = part.reader(obs_topic.value(), dds::defaultObservationQos());
  auto writer = part.writer(feat_topic.value(), dds::defaultFeatureQos());
  if (!reader || !writer) {
    std::fprintf(stderr, "drift-ddsbackbone: %s%s\n", reader ? "" : reader.error().c_str(),
                 writer ? "" : writer.error().c_str());
    return 1;
  }
  dds::Entity ws(dds_create_waitset(part.get()));
  dds::Entity rc(dds_create_readcondition(reader->get(), DDS_ANY_STATE));
  if (!ws.valid() || !rc.valid() || dds_waitset_attach(ws.get(), rc.get(), 0) != DDS_RETCODE_OK) {
    std::fprintf(stderr, "drift-ddsbackbone: waitset setup failed\n");
    return 1;
  }
  std::fprintf(stderr, "drift-ddsbackbone: serving %s -> %s, %u cameras, %u tokens x %u dim\n",
               names.observation.c_str(), names.features.c_str(), o.cameras, o.tokens, o.dim);

  std::map<uint32_t, Frame> newest;  // by camera id
  std::vector<uint64_t> last_used;   // frame_seq of each camera in the last features
  std::vector<float> data(size_t{o.tokens} * o.dim);
  std::vector<uint8_t> is_image(o.tokens), valid(o.tokens);
  uint64_t observations = 0, features = 0;
  std::vector<int64_t> compute_ns;  // computeFeatures() of the first 65536 feature frames
  compute_ns.reserve(1 << 16);
  const int64_t t0 = monotonicNs();
  while (!g_stop.load(std::memory_order_relaxed)) {
    if (o.duration_s > 0 && static_cast<double>(monotonicNs() - t0) * 1e-9 >= o.duration_s) break;
    if (o.count > 0 && features >= o.count) break;
    dds_attach_t trig[1];
    if (dds_waitset_wait(ws.get(), trig, 1, DDS_MSECS(100)) <= 0) continue;
    constexpr int kBatch = 8;
    void* buf[kBatch] = {};
    dds_sample_info_t info[kBatch];
    const dds_return_t n = dds_take(reader->get(), buf, info, kBatch, kBatch);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      const auto& s = *static_cast<const drift_msg_ObservationFrame*>(buf[i]);
      if (s.rgb._length != uint64_t{s.width} * s.height * 3) continue;  // malformed: skip
      ++observations;
      Frame& f = newest[s.camera];
      f.frame_seq = s.frame_seq;
      f.capture_ns = s.capture_ns;
      f.step = s.step;
      f.state_ns = s.state_ns;
      f.width = s.width;
      f.height = s.height;
      f.rgb.assign(s.rgb._buffer, s.rgb._buffer + s.rgb._length);
      f.robot = s.robot;
      f.instruction = s.instruction;
    }
    if (n > 0) dds_return_loan(reader->get(), buf, n);
    if (newest.size() < o.cameras) continue;

    // The newest frame of each of the C lowest cameras, once every one of them has a frame
    // newer than the set used last time. Cameras capture independently (each frame is paired
    // with the state of its own instant), so the stamps of the set are those of its oldest
    // frame, as on the shm board.
    std::vector<const Frame*> used;
    std::vector<uint64_t> seqs;
    for (const auto& [cam, f] : newest) {
      if (used.size() == o.cameras) break;
      used.push_back(&f);
      seqs.push_back(f.frame_seq);
    }
    bool all_new = true;
    for (size_t i = 0; i < last_used.size() && i < seqs.size(); ++i)
      all_new = all_new && seqs[i] != last_used[i];
    if (!all_new) continue;

    std::vector<drift::tools::FrameView> views;
    const Frame* oldest_frame = used[0];
    for (const Frame* f : used) {
      views.push_back({f->width, f->height, f->rgb.data()});
      if (f->capture_ns < oldest_frame->capture_ns) oldest_frame = f;
    }
    const int64_t oldest = oldest_frame->capture_ns;
    const int64_t c0 = monotonicNs();
    if (!drift::tools::computeFeatures(views, used[0]->instruction, o.tokens, o.dim, data.data(),
                                       is_image.data(), valid.data())) {
      std::fprintf(stderr, "drift-ddsbackbone: --tokens must be at least --cameras + 1\n");
      return 2;
    }
    if (compute_ns.size() < compute_ns.capacity()) compute_ns.push_back(monotonicNs() - c0);
    if (o.delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(o.delay_ms));

    drift_msg_FeatureFrame ff{};
    std::snprintf(ff.robot, sizeof(ff.robot), "%s", used[0]->robot.c_str());
    ff.feature_seq = features + 1;
    ff.obs_frame_seq._buffer = seqs.data();
    ff.obs_frame_seq._length = ff.obs_frame_seq._maximum = static_cast<uint32_t>(seqs.size());
    ff.obs_capture_ns = oldest;
    ff.obs_step = oldest_frame->step;
    ff.obs_state_ns = oldest_frame->state_ns;
    ff.tokens = o.tokens;
    ff.dim = o.dim;
    ff.data._buffer = data.data();
    ff.data._length = ff.data._maximum = static_cast<uint32_t>(data.size());
    ff.is_image._buffer = is_image.data();
    ff.is_image._length = ff.is_image._maximum = o.tokens;
    ff.valid._buffer = valid.data();
    ff.valid._length = ff.valid._maximum = o.tokens;
    if (const dds_return_t w = dds_write(writer->get(), &ff); w != DDS_RETCODE_OK) {
      std::fprintf(stderr, "drift-ddsbackbone: write: %s\n", dds_strretcode(w));
      continue;
    }
    ++features;
    last_used = seqs;
  }
  // Let the reliable writer deliver the last frame before the participant goes away.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::sort(compute_ns.begin(), compute_ns.end());
  const double compute_us =
      compute_ns.empty() ? 0.0 : static_cast<double>(compute_ns[compute_ns.size() / 2]) * 1e-3;
  std::fprintf(stderr,
               "drift-ddsbackbone: observations %llu features %llu compute median %.1f us\n",
               static_cast<unsigned long long>(observations),
               static_cast<unsigned long long>(features), compute_us);
  return 0;
}

int bench(const Options& o, dds::Participant& part) {
  const dds::VisionTopicNames names = dds::visionTopicNames(o.prefix);
  auto pub = dds::VisionObservationPublisher::create(part, {names.observation});
  dds::VisionFeatureSubscriberConfig sc;
  sc.topic = names.features;
  sc.limits.dim = o.dim;
  sc.limits.max_tokens = o.tokens;
  auto sub = dds::VisionFeatureSubscriber::create(part, sc);
  if (!pub || !sub) {
    std::fprintf(stderr, "drift-ddsbackbone: %s%s\n", pub ? "" : pub.error().c_str(),
                 sub ? "" : sub.error().c_str());
    return 1;
  }
  const int64_t wait_until = monotonicNs() + 10'000'000'000LL;
  while ((pub.value()->matchedReaders() == 0 || sub.value()->matchedWriters() == 0) &&
         monotonicNs() < wait_until && !g_stop.load(std::memory_order_relaxed)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (pub.value()->matchedReaders() == 0 || sub.value()->matchedWriters() == 0) {
    std::fprintf(stderr, "drift-ddsbackbone: no backbone matched within 10 s\n");
    return 1;
  }
  std::vector<uint8_t> rgb(size_t{o.width} * o.height * 3);
  const std::vector<double> q(7, 0.1);
  dds::FeatureIn f;
  std::vector<double> rtt_us;
  constexpr uint32_t kWarmup = 20;
  uint32_t lost = 0;
  for (uint32_t i = 1; i <= o.bench + kWarmup && !g_stop.load(std::memory_order_relaxed); ++i) {
    std::memset(rgb.data(), static_cast<int>(i & 0xFF), rgb.size());
    dds::ObservationIn obs;
    obs.robot = "bench";
    obs.camera_name = "cam0";
    obs.frame_seq = i;
    obs.capture_ns = monotonicNs();
    obs.step = i;
    obs.state_ns = obs.capture_ns;
    obs.q = q;
    obs.width = o.width;
    obs.height = o.height;
    obs.rgb = rgb;
    obs.instruction = "pick up the cube";
    obs.instruction_seq = 1;
    if (auto r = pub.value()->publish(obs); !r) {
      std::fprintf(stderr, "drift-ddsbackbone: %s\n", r.error().c_str());
      return 1;
    }
    bool got = false;
    const int64_t deadline = obs.capture_ns + 1'000'000'000LL;
    while (!got && monotonicNs() < deadline) {
      if (sub.value()->waitAndPoll(f, DDS_MSECS(50)) && f.obs_frame_seq[0] == i) got = true;
    }
    if (!got) {
      ++lost;
    } else if (i > kWarmup) {
      rtt_us.push_back(static_cast<double>(f.received_ns - obs.capture_ns) * 1e-3);
    }
  }
  if (rtt_us.empty()) {
    std::fprintf(stderr, "drift-ddsbackbone: no round trip completed\n");
    return 1;
  }
  std::sort(rtt_us.begin(), rtt_us.end());
  auto pct = [&](double p) {
    return rtt_us[std::min(rtt_us.size() - 1,
                           static_cast<size_t>(p * static_cast<double>(rtt_us.size())))];
  };
  const auto c = sub.value()->counters();
  std::printf(
      "bench: %ux%u rgb (%zu B) -> %u x %u features (%zu B): %zu round trips, lost %u, "
      "rejected %llu\n  rtt_us median %.1f p90 %.1f p99 %.1f min %.1f max %.1f\n",
      o.width, o.height, rgb.size(), o.tokens, o.dim, size_t{o.tokens} * o.dim * 4, rtt_us.size(),
      lost, static_cast<unsigned long long>(c.rejectedTotal()), pct(0.5), pct(0.9), pct(0.99),
      rtt_us.front(), rtt_us.back());
  if (!o.bench_json.empty()) {
    std::ofstream out(o.bench_json);
    out << "{\"width\": " << o.width << ", \"height\": " << o.height << ", \"tokens\": " << o.tokens
        << ", \"dim\": " << o.dim << ", \"samples\": " << rtt_us.size() << ", \"lost\": " << lost
        << ", \"rejected\": " << c.rejectedTotal() << ", \"median_us\": " << pct(0.5)
        << ", \"p90_us\": " << pct(0.9) << ", \"p99_us\": " << pct(0.99)
        << ", \"max_us\": " << rtt_us.back() << "}\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return usage(("missing value for " + a).c_str());
    const char* v = argv[++i];
    auto num = [v] { return static_cast<uint32_t>(std::strtoul(v, nullptr, 10)); };
    if (a == "--domain") {
      o.domain = num();
    } else if (a == "--cyclonedds-config") {
      o.cyclone_config = std::filesystem::absolute(v).string();
    } else if (a == "--prefix") {
      o.prefix = v;
    } else if (a == "--dim") {
      o.dim = num();
    } else if (a == "--tokens") {
      o.tokens = num();
    } else if (a == "--cameras") {
      o.cameras = num();
    } else if (a == "--count") {
      o.count = std::strtoull(v, nullptr, 10);
    } else if (a == "--delay-ms") {
      o.delay_ms = num();
    } else if (a == "--duration") {
      o.duration_s = std::atof(v);
    } else if (a == "--bench") {
      o.bench = num();
    } else if (a == "--width") {
      o.width = num();
    } else if (a == "--height") {
      o.height = num();
    } else if (a == "--bench-json") {
      o.bench_json = v;
    } else {
      return usage(("unknown option " + a).c_str());
    }
  }
  if (o.dim == 0 || o.tokens == 0 || o.tokens > dds::kVisionMaxTokens ||
      uint64_t{o.tokens} * o.dim > dds::kVisionMaxFeatureFloats) {
    return usage("need 0 < --tokens <= 1024, --dim > 0 and tokens * dim <= 4194304");
  }
  if (o.cameras == 0 || o.cameras > dds::kVisionMaxObsFrames || o.tokens < o.cameras + 1) {
    return usage("need 1 <= --cameras <= 8 and --tokens >= --cameras + 1");
  }
  auto part = dds::Participant::create(dds::ParticipantConfig{o.domain, o.cyclone_config});
  if (!part) {
    std::fprintf(stderr, "drift-ddsbackbone: %s\n", part.error().c_str());
    return 1;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  return o.bench > 0 ? bench(o, *part.value()) : serve(o, *part.value());
}
