#include "vision/sensors/preprocess.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace drift::vision {

Preprocessor::Preprocessor(const PreprocessConfig& cfg) : cfg_(cfg) {}

Preprocessor::Geometry Preprocessor::geometry(int src_w, int src_h) const {
  const int out_w = cfg_.width;
  const int out_h = cfg_.height;
  Geometry g{cv::Rect(0, 0, src_w, src_h), cv::Rect(0, 0, out_w, out_h)};
  if (src_w <= 0 || src_h <= 0) return g;
  // Compare aspect ratios exactly in integers: src_w / src_h vs out_w / out_h.
  const int64_t lhs = int64_t{src_w} * out_h;
  const int64_t rhs = int64_t{out_w} * src_h;
  switch (cfg_.resize) {
    case ResizeMode::kStretch:
      break;
    case ResizeMode::kLetterbox: {
      int w = out_w;
      int h = out_h;
      if (lhs > rhs) {  // source is wider: full width, fewer rows
        h = static_cast<int>(std::lround(static_cast<double>(src_h) * out_w / src_w));
      } else if (lhs < rhs) {  // source is taller: full height, fewer columns
        w = static_cast<int>(std::lround(static_cast<double>(src_w) * out_h / src_h));
      }
      w = std::clamp(w, 1, out_w);
      h = std::clamp(h, 1, out_h);
      g.dst = cv::Rect((out_w - w) / 2, (out_h - h) / 2, w, h);
      break;
    }
    case ResizeMode::kCrop: {
      int w = src_w;
      int h = src_h;
      if (lhs > rhs) {  // source is wider: keep all rows, the middle columns
        w = static_cast<int>(std::lround(static_cast<double>(src_h) * out_w / out_h));
      } else if (lhs < rhs) {  // source is taller: keep all columns, the middle rows
        h = static_cast<int>(std::lround(static_cast<double>(src_w) * out_h / out_w));
      }
      w = std::clamp(w, 1, src_w);
      h = std::clamp(h, 1, src_h);
      g.src = cv::Rect((src_w - w) / 2, (src_h - h) / 2, w, h);
      break;
    }
  }
  return g;
}

void Preprocessor::buildAxis(int src_len, int dst_len, Axis& a) {
  const auto n = static_cast<size_t>(dst_len);
  a.first.assign(n, 0);
  a.count.assign(n, 0);
  const double scale = static_cast<double>(src_len) / dst_len;
  if (scale > 1.0) {
    // Shrinking: each output averages the source interval [i * scale, (i + 1) * scale),
    // partial pixels weighted by their overlap (OpenCV's INTER_AREA).
    a.k = static_cast<int>(std::ceil(scale)) + 1;
    a.w.assign(n * static_cast<size_t>(a.k), 0.0F);
    for (int i = 0; i < dst_len; ++i) {
      const double lo = i * scale;
      const double hi = std::min((i + 1) * scale, static_cast<double>(src_len));
      const int j0 = static_cast<int>(std::floor(lo));
      const int j1 = std::min(static_cast<int>(std::ceil(hi)) - 1, src_len - 1);
      a.first[i] = j0;
      a.count[i] = j1 - j0 + 1;
      for (int j = j0; j <= j1; ++j) {
        const double w = std::min(hi, j + 1.0) - std::max(lo, static_cast<double>(j));
        a.w[static_cast<size_t>(i) * a.k + (j - j0)] = static_cast<float>(std::max(w, 0.0) / scale);
      }
    }
  } else {
    // Enlarging (or equal): bilinear with pixel centers at +0.5 (OpenCV's INTER_LINEAR).
    a.k = 2;
    a.w.assign(n * 2, 0.0F);
    for (int i = 0; i < dst_len; ++i) {
      const double x = (i + 0.5) * scale - 0.5;
      int j0 = static_cast<int>(std::floor(x));
      double f = x - j0;
      if (j0 < 0) {
        j0 = 0;
        f = 0.0;
      }
      if (j0 >= src_len - 1) {
        j0 = src_len - 1;
        f = 0.0;
      }
      a.first[i] = j0;
      a.count[i] = f > 0.0 ? 2 : 1;
      a.w[static_cast<size_t>(i) * 2] = static_cast<float>(1.0 - f);
      a.w[static_cast<size_t>(i) * 2 + 1] = static_cast<float>(f);
    }
  }
}

void Preprocessor::prepare(int src_w, int src_h, int channels) {
  if (src_w == prepared_w_ && src_h == prepared_h_ && channels == prepared_cn_) return;
  geom_ = geometry(src_w, src_h);
  buildAxis(geom_.src.width, geom_.dst.width, ax_);
  buildAxis(geom_.src.height, geom_.dst.height, ay_);
  vacc_.assign(static_cast<size_t>(geom_.src.width) * channels, 0.0F);
  if (channels == 1) {
    order_ = {0, 0, 0};
  } else if (cfg_.rgb) {
    order_ = {2, 1, 0};
  } else {
    order_ = {0, 1, 2};
  }
  prepared_w_ = src_w;
  prepared_h_ = src_h;
  prepared_cn_ = channels;
}

void Preprocessor::toRgb(const cv::Mat& bgr, std::span<uint8_t> rgb_hwc) {
  if (rgb_hwc.size() < rgbBytes()) {
    throw std::invalid_argument("Preprocessor::toRgb: output buffer holds " +
                                std::to_string(rgb_hwc.size()) + " bytes, needs " +
                                std::to_string(rgbBytes()));
  }
  if (bgr.empty()) throw std::invalid_argument("Preprocessor::toRgb: empty frame");
  const int cn = bgr.channels();
  if (bgr.depth() != CV_8U || bgr.dims != 2 || (cn != 1 && cn != 3 && cn != 4)) {
    throw std::invalid_argument("Preprocessor::toRgb: unsupported frame type " +
                                std::to_string(bgr.type()) + " (expected 8-bit, 1/3/4 channels)");
  }
  prepare(bgr.cols, bgr.rows, cn);
  const cv::Rect& s = geom_.src;
  const cv::Rect& d = geom_.dst;
  const int out_w = cfg_.width;
  const size_t out_stride = static_cast<size_t>(out_w) * 3;
  uint8_t* out = rgb_hwc.data();

  // Letterbox border: the pad value is the same on every channel, so rows are memsets.
  if (d.width != out_w || d.height != cfg_.height) {
    for (int y = 0; y < cfg_.height; ++y) {
      uint8_t* row = out + static_cast<size_t>(y) * out_stride;
      if (y < d.y || y >= d.y + d.height) {
        std::memset(row, cfg_.pad_value, out_stride);
      } else {
        std::memset(row, cfg_.pad_value, static_cast<size_t>(d.x) * 3);
        const size_t right = static_cast<size_t>(d.x + d.width) * 3;
        std::memset(row + right, cfg_.pad_value, out_stride - right);
      }
    }
  }

  const int o0 = order_[0];
  const int o1 = order_[1];
  const int o2 = order_[2];
  if (s.width == d.width && s.height == d.height) {
    // No resize: a channel reorder (and crop / offset) only.
    for (int y = 0; y < d.height; ++y) {
      const uint8_t* p = bgr.ptr<uint8_t>(s.y + y) + static_cast<size_t>(s.x) * cn;
      uint8_t* o = out + static_cast<size_t>(d.y + y) * out_stride + static_cast<size_t>(d.x) * 3;
      for (int x = 0; x < d.width; ++x, p += cn, o += 3) {
        o[0] = p[o0];
        o[1] = p[o1];
        o[2] = p[o2];
      }
    }
    return;
  }

  // Separable resampling, vertical pass first: each output row is a weighted sum of a few
  // source rows over the used columns (one contiguous loop the compiler vectorizes), then
  // the horizontal taps pick from that row, reorder the channels and round into the output.
  const size_t src_len = static_cast<size_t>(s.width) * cn;
  float* acc = vacc_.data();
  for (int y = 0; y < d.height; ++y) {
    const float* wy = ay_.w.data() + static_cast<size_t>(y) * ay_.k;
    std::fill(vacc_.begin(), vacc_.end(), 0.0F);
    for (int t = 0; t < ay_.count[y]; ++t) {
      const uint8_t* p = bgr.ptr<uint8_t>(s.y + ay_.first[y] + t) + static_cast<size_t>(s.x) * cn;
      const float wt = wy[t];
      for (size_t x = 0; x < src_len; ++x)
        acc[x] += wt * static_cast<float>(p[x]);
    }
    uint8_t* o = out + static_cast<size_t>(d.y + y) * out_stride + static_cast<size_t>(d.x) * 3;
    for (int i = 0; i < d.width; ++i, o += 3) {
      const float* p = acc + static_cast<size_t>(ax_.first[i]) * cn;
      const float* wx = ax_.w.data() + static_cast<size_t>(i) * ax_.k;
      float a0 = 0.5F;  // + 0.5: the truncation below rounds to nearest
      float a1 = 0.5F;
      float a2 = 0.5F;
      for (int t = 0; t < ax_.count[i]; ++t, p += cn) {
        a0 += wx[t] * p[o0];
        a1 += wx[t] * p[o1];
        a2 += wx[t] * p[o2];
      }
      o[0] = static_cast<uint8_t>(std::clamp(a0, 0.0F, 255.0F));
      o[1] = static_cast<uint8_t>(std::clamp(a1, 0.0F, 255.0F));
      o[2] = static_cast<uint8_t>(std::clamp(a2, 0.0F, 255.0F));
    }
  }
}

void normalizeChw(std::span<const uint8_t> rgb_hwc, int w, int h, const std::array<float, 3>& mean,
                  const std::array<float, 3>& stddev, std::span<float> chw) {
  const size_t plane = static_cast<size_t>(w) * static_cast<size_t>(h);
  if (w <= 0 || h <= 0 || rgb_hwc.size() < plane * 3 || chw.size() < plane * 3) {
    throw std::invalid_argument("normalizeChw: buffers smaller than 3 x w x h");
  }
  // (v / 255 - mean) / std == v * scale + bias, one multiply-add per value.
  std::array<float, 3> scale{};
  std::array<float, 3> bias{};
  for (size_t c = 0; c < 3; ++c) {
    scale[c] = 1.0F / (255.0F * stddev[c]);
    bias[c] = -mean[c] / stddev[c];
  }
  float* r = chw.data();
  float* g = r + plane;
  float* b = g + plane;
  const uint8_t* p = rgb_hwc.data();
  for (size_t i = 0; i < plane; ++i, p += 3) {
    r[i] = static_cast<float>(p[0]) * scale[0] + bias[0];
    g[i] = static_cast<float>(p[1]) * scale[1] + bias[1];
    b[i] = static_cast<float>(p[2]) * scale[2] + bias[2];
  }
}

}  // namespace drift::vision
