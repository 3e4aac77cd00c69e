#include "record/camera_recorder.hpp"

// jpeglib.h needs size_t and FILE declared first.
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
// clang-format off
#include <jpeglib.h>
// clang-format on

#include <algorithm>
#include <nlohmann/json.hpp>

namespace drift::record {

using nlohmann::json;

namespace {

// libjpeg's default error handler exits the process: this one jumps back to encodeJpeg.
// The output buffer lives here too: what a longjmp returns to must not be a register local.
struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  unsigned char* buf;
  unsigned long len;  // NOLINT(google-runtime-int): libjpeg's type
};

[[noreturn]] void jpegErrorExit(j_common_ptr cinfo) {
  std::longjmp(reinterpret_cast<JpegError*>(cinfo->err)->jump, 1);  // NOLINT
}

// RGB (HWC, u8) -> baseline JPEG in `out`. libjpeg (libjpeg62-turbo) rather than OpenCV's
// imencode: linking OpenCV into driftd starts threads before main(), which driftd's signal
// guard refuses (daemon/signal_guard.hpp).
bool encodeJpeg(const uint8_t* rgb, uint32_t width, uint32_t height, int quality,
                std::vector<uint8_t>& out) {
  jpeg_compress_struct cinfo{};
  JpegError err{};
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = jpegErrorExit;
  if (setjmp(err.jump) != 0) {  // NOLINT(cert-err52-cpp): libjpeg's error protocol
    jpeg_destroy_compress(&cinfo);
    std::free(err.buf);  // NOLINT(cppcoreguidelines-no-malloc): jpeg_mem_dest's buffer
    return false;
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &err.buf, &err.len);
  cinfo.image_width = width;
  cinfo.image_height = height;
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  const size_t stride = static_cast<size_t>(width) * 3;
  while (cinfo.next_scanline < cinfo.image_height) {
    // libjpeg's API takes non-const rows; it only reads them.
    JSAMPROW row = const_cast<uint8_t*>(rgb + cinfo.next_scanline * stride);  // NOLINT
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  out.assign(err.buf, err.buf + err.len);
  jpeg_destroy_compress(&cinfo);
  std::free(err.buf);  // NOLINT(cppcoreguidelines-no-malloc): jpeg_mem_dest's buffer
  return true;
}

}  // namespace

void base64Encode(const uint8_t* data, size_t n, std::string& out) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  out.clear();
  out.reserve((n + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 3 <= n; i += 3) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    out.push_back(kAlphabet[(v >> 18) & 63U]);
    out.push_back(kAlphabet[(v >> 12) & 63U]);
    out.push_back(kAlphabet[(v >> 6) & 63U]);
    out.push_back(kAlphabet[v & 63U]);
  }
  if (i < n) {
    const bool two = i + 1 < n;
    const uint32_t v = (uint32_t{data[i]} << 16) | (two ? uint32_t{data[i + 1]} << 8 : 0U);
    out.push_back(kAlphabet[(v >> 18) & 63U]);
    out.push_back(kAlphabet[(v >> 12) & 63U]);
    out.push_back(two ? kAlphabet[(v >> 6) & 63U] : '=');
    out.push_back('=');
  }
}

CameraRecorder::CameraRecorder(std::string board_name, const config::RecordingConfig& rc)
    : name_(std::move(board_name)),
      quality_(rc.jpeg_quality),
      min_period_ns_(rc.cameras_max_fps > 0.0 ? static_cast<int64_t>(1e9 / rc.cameras_max_fps)
                                              : 0) {}

void CameraRecorder::beginEpisode() {
  channels_ = false;
  std::fill(last_seq_.begin(), last_seq_.end(), 0);
  std::fill(last_written_.begin(), last_written_.end(), 0);
}

bool CameraRecorder::tryOpen(int64_t now_ns) {
  if (board_) {
    return true;
  }
  if (now_ns < next_open_ns_) {
    return false;
  }
  next_open_ns_ = now_ns + 200'000'000;
  auto b = vision::ObservationBoard::open(name_, vision::BoardAccess::kRead);
  if (!b) {
    return false;  // not created yet (the MuJoCo HAL's renderer starts later)
  }
  board_.emplace(std::move(b.value()));
  const uint32_t n = board_->cameras();
  last_seq_.assign(n, 0);
  last_written_.assign(n, 0);
  pixels_.resize(board_->pixelBytes());
  return true;
}

Result<void> CameraRecorder::addChannels(McapWriter& w) {
  // Foxglove's JSON schema of foxglove.CompressedImage (the name makes Studio's Image panel
  // show it), with this project's fields beside the four it defines.
  const json time = {{"type", "object"},
                     {"properties",
                      {{"sec", {{"type", "integer"}, {"minimum", 0}}},
                       {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
  const json integer = {{"type", "integer"}};
  const json schema = {{"title", "foxglove.CompressedImage"},
                       {"type", "object"},
                       {"properties",
                        {{"timestamp", time},
                         {"frame_id", {{"type", "string"}}},
                         {"data", {{"type", "string"}, {"contentEncoding", "base64"}}},
                         {"format", {{"type", "string"}}},
                         {"camera", {{"type", "string"}}},
                         {"frame_seq", integer},
                         {"capture_ns", integer},
                         {"step", integer},
                         {"state_ns", integer},
                         {"width", integer},
                         {"height", integer},
                         {"source_format", {{"type", "string"}}},
                         {"q", {{"type", "array"}, {"items", {{"type", "number"}}}}}}}};
  auto s = w.addSchema("foxglove.CompressedImage", "jsonschema", schema.dump());
  if (!s) {
    return makeError(s.error());
  }
  channel_.clear();
  for (uint32_t c = 0; c < board_->cameras(); ++c) {
    auto ch = w.addChannel(s.value(), kTopicCameraPrefix + board_->cameraName(c), "json",
                           {{"board", name_}, {"camera", board_->cameraName(c)}});
    if (!ch) {
      return makeError(ch.error());
    }
    channel_.push_back(ch.value());
  }
  channels_ = true;
  return {};
}

Result<void> CameraRecorder::poll(McapWriter& w, int64_t now_ns) {
  if (!tryOpen(now_ns)) {
    return {};
  }
  if (!channels_) {
    if (auto r = addChannels(w); !r) {
      return r;
    }
  }
  const uint32_t width = board_->width();
  const uint32_t height = board_->height();
  for (uint32_t c = 0; c < board_->cameras(); ++c) {
    const uint64_t latest = board_->latestFrameSeq(c);
    if (latest == 0 || latest == last_seq_[c]) {
      continue;
    }
    vision::ObservationMeta meta;
    const vision::BoardStatus st = board_->readLatest(c, meta, pixels_);
    if (st != vision::BoardStatus::kOk) {
      // Busy (the writer lapped this reader twice) or corrupt: this frame is lost; the next
      // poll tries the camera's next one.
      ++c_.dropped;
      last_seq_[c] = latest;
      continue;
    }
    // Frames between the last one handled and this one were replaced before the writer thread
    // came round (not on the episode's first frame: those are older than the episode).
    if (last_seq_[c] != 0 && meta.frame_seq > last_seq_[c] + 1) {
      c_.dropped += meta.frame_seq - last_seq_[c] - 1;
    }
    last_seq_[c] = meta.frame_seq;
    if (min_period_ns_ > 0 && last_written_[c] != 0 &&
        meta.capture_ns - last_written_[c] < min_period_ns_) {
      ++c_.skipped;
      continue;
    }
    const bool ok = encodeJpeg(pixels_.data(), width, height, quality_, jpeg_);
    if (!ok) {
      ++c_.dropped;
      continue;
    }
    base64Encode(jpeg_.data(), jpeg_.size(), b64_);
    const int64_t t = meta.capture_ns;
    json q = json::array();
    for (uint32_t j = 0; j < meta.joints && j < vision::kObsMaxJoints; ++j) {
      q.push_back(meta.q[j]);
    }
    const json m = {{"timestamp", {{"sec", t / 1'000'000'000}, {"nsec", t % 1'000'000'000}}},
                    {"frame_id", board_->cameraName(c)},
                    {"format", "jpeg"},
                    {"camera", board_->cameraName(c)},
                    {"frame_seq", meta.frame_seq},
                    {"capture_ns", meta.capture_ns},
                    {"step", meta.step},
                    {"state_ns", meta.state_ns},
                    {"width", meta.width},
                    {"height", meta.height},
                    {"source_format", "rgb8"},
                    {"q", std::move(q)},
                    {"data", b64_}};
    // Log time: the capture (CLOCK_MONOTONIC, the clock of the ticks' log times).
    if (auto r = w.write(channel_[c], static_cast<uint64_t>(t), m.dump()); !r) {
      return r;
    }
    last_written_[c] = t;
    ++c_.frames;
    c_.bytes += jpeg_.size();
  }
  return {};
}

}  // namespace drift::record
