// Load, validation and the public API of the encoder; the image path is in
// encoder_forward.cpp.
#include "vision/encoder/vision_encoder.hpp"

#include <algorithm>
#include <cmath>

#include "vision/encoder/encoder_config.hpp"
#include "vision/encoder/encoder_impl.hpp"
#include "policy/head/safetensors.hpp"

namespace drift::vision {

using policy::TensorInfo;

const char* encoderStatusMessage(EncoderStatus s) noexcept {
  switch (s) {
    case EncoderStatus::kOk:
      return "ok";
    case EncoderStatus::kBadCameraCount:
      return "no camera image, or more cameras than the max_cameras the encoder was loaded for";
    case EncoderStatus::kBadImageSize:
      return "an image is not [3, image_size, image_size] floats (or RGB8 [image_size, "
             "image_size, 3] bytes)";
    case EncoderStatus::kNonFiniteImage:
      return "an image contains NaN or infinity";
    case EncoderStatus::kTooManyTextTokens:
      return "more text ids than max_text_tokens";
    case EncoderStatus::kBadTextId:
      return "a text id is outside [1, vocab size)";
    case EncoderStatus::kBadOutputShape:
      return "tokens / is_image / valid do not hold [S, vl_dim] / [S] / [S] for the inputs";
  }
  return "unknown encoder status";
}

namespace {

class Loader {
 public:
  explicit Loader(const SafetensorsFile& f) : f_(f) {}

  // nn.Linear: weight [out, in] row-major, bias [out].
  Result<void> linear(const std::string& name, LinearWeights& l) {
    const TensorInfo& w = *f_.find(name + ".weight");
    auto wd = f_.readAllF32(w);
    if (!wd) return makeError(wd.error());
    const auto out = static_cast<Eigen::Index>(w.shape[0]);
    const auto in = static_cast<Eigen::Index>(w.shape[1]);
    l.w = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        wd->data(), out, in);
    return vec(name + ".bias", l.b);
  }

  Result<void> norm(const std::string& name, NormWeights& n) {
    auto r = vec(name + ".weight", n.gamma);
    if (!r) return r;
    return vec(name + ".bias", n.beta);
  }

  // nn.Embedding [rows, width] row-major == column-major [width, rows].
  Result<void> table(const std::string& name, Mat& m) {
    const TensorInfo& t = *f_.find(name);
    m.resize(static_cast<Eigen::Index>(t.shape[1]), static_cast<Eigen::Index>(t.shape[0]));
    return f_.readF32(t, 0, t.numel, m.data());
  }

 private:
  Result<void> vec(const std::string& name, Vec& v) {
    const TensorInfo& t = *f_.find(name);
    v.resize(static_cast<Eigen::Index>(t.numel));
    return f_.readF32(t, 0, t.numel, v.data());
  }

  const SafetensorsFile& f_;
};

}  // namespace

Result<EncoderWeights> loadEncoderWeights(const SafetensorsFile& file, const EncoderDims& d) {
  auto checked = checkEncoderTensors(file, d);
  if (!checked) return makeError(checked.error());
  Loader ld(file);
  EncoderWeights w;
  std::vector<Result<void>> rs;
  auto check = [&](Result<void> r) -> bool {
    if (!r) rs.push_back(std::move(r));
    return rs.empty();
  };
  check(ld.linear("patch_embed", w.patch_embed)) && check(ld.table("pos_emb.weight", w.pos_emb)) &&
      check(ld.table("cam_emb.weight", w.cam_emb)) && check(ld.norm("final_norm", w.final_norm)) &&
      check(ld.linear("proj", w.proj)) && check(ld.table("text_emb.weight", w.text_emb)) &&
      check(ld.table("text_pos.weight", w.text_pos));
  w.blocks.resize(static_cast<std::size_t>(d.n_blocks));
  for (int b = 0; b < d.n_blocks && rs.empty(); ++b) {
    const std::string p = "blocks." + std::to_string(b) + ".";
    EncoderBlockWeights& bw = w.blocks[static_cast<std::size_t>(b)];
    check(ld.norm(p + "norm1", bw.norm1)) && check(ld.linear(p + "attn.qkv", bw.qkv)) &&
        check(ld.linear(p + "attn.out", bw.out)) && check(ld.norm(p + "norm2", bw.norm2)) &&
        check(ld.linear(p + "mlp.fc1", bw.fc1)) && check(ld.linear(p + "mlp.fc2", bw.fc2));
  }
  if (!rs.empty()) return makeError(rs.front().error());
  return w;
}

VisionEncoder::VisionEncoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VisionEncoder::VisionEncoder(VisionEncoder&&) noexcept = default;
VisionEncoder& VisionEncoder::operator=(VisionEncoder&&) noexcept = default;
VisionEncoder::~VisionEncoder() = default;

Result<VisionEncoder> VisionEncoder::load(const std::string& path, int max_cameras, int threads,
                                          const std::vector<int>& cpus) {
  auto file = SafetensorsFile::open(path);
  if (!file) return makeError(file.error());
  auto dims = parseEncoderConfig(file->metadata(), path);
  if (!dims) return makeError(dims.error());
  if (max_cameras < 1 || max_cameras > dims->max_cameras) {
    return makeError(path + ": max_cameras " + std::to_string(max_cameras) + " is outside [1, " +
                     std::to_string(dims->max_cameras) + "] (the file's camera embeddings)");
  }
  if (threads < 1 || threads > 256) {
    return makeError("encoder threads must be in [1, 256], got " + std::to_string(threads));
  }
  auto tok = Tokenizer::create(dims->vocab, dims->max_text_tokens, path);
  if (!tok) return makeError(tok.error());
  auto weights = loadEncoderWeights(*file, *dims);
  if (!weights) return makeError(weights.error());
  auto pool = ThreadPool::create(threads, cpus);
  if (!pool) return makeError(pool.error());

  auto impl = std::make_unique<Impl>();
  impl->dims = std::move(*dims);
  impl->w = std::move(*weights);
  impl->tokenizer = std::move(*tok);
  impl->pool = std::move(*pool);
  impl->max_cameras = max_cameras;
  impl->prepare();
  return VisionEncoder(std::move(impl));
}

const EncoderDims& VisionEncoder::dims() const noexcept {
  return impl_->dims;
}

int VisionEncoder::maxCameras() const noexcept {
  return impl_->max_cameras;
}

int VisionEncoder::outputTokens(int n_cameras) const noexcept {
  return n_cameras * impl_->dims.image_tokens + impl_->dims.max_text_tokens;
}

std::vector<std::int32_t> VisionEncoder::tokenize(std::string_view instruction) const {
  return impl_->tokenizer.tokenize(instruction);
}

int VisionEncoder::tokenize(std::string_view instruction,
                            std::span<std::int32_t> ids) const noexcept {
  return impl_->tokenizer.tokenize(instruction, ids);
}

EncoderStatus VisionEncoder::preprocessRgb8(std::span<const std::uint8_t> rgb,
                                            std::span<float> chw) const noexcept {
  // allocation-free
  const auto s = static_cast<std::size_t>(impl_->dims.image_size);
  const std::size_t plane = s * s;
  if (rgb.size() != 3 * plane || chw.size() != 3 * plane) return EncoderStatus::kBadImageSize;
  for (std::size_t ch = 0; ch < 3; ++ch) {
    // (v / 255 - mean) / std in float32, the reference's exact operation order.
    const float mean = impl_->dims.mean[ch], sd = impl_->dims.std[ch];
    float* dst = chw.data() + ch * plane;
    for (std::size_t i = 0; i < plane; ++i)
      dst[i] = (static_cast<float>(rgb[i * 3 + ch]) / 255.0f - mean) / sd;
  }
  return EncoderStatus::kOk;
}

EncoderStatus VisionEncoder::encodeText(std::span<const std::int32_t> ids, std::span<float> tokens,
                                        std::span<std::uint8_t> is_image,
                                        std::span<std::uint8_t> valid) const noexcept {
  // allocation-free
  const EncoderDims& d = impl_->dims;
  const auto T = static_cast<std::size_t>(d.max_text_tokens);
  const auto vl = static_cast<std::size_t>(d.vl_dim);
  if (ids.size() > T) return EncoderStatus::kTooManyTextTokens;
  for (std::int32_t id : ids) {
    if (id < 1 || id >= static_cast<std::int32_t>(d.vocab.size())) return EncoderStatus::kBadTextId;
  }
  if (tokens.size() != T * vl || is_image.size() != T || valid.size() != T) {
    return EncoderStatus::kBadOutputShape;
  }
  const Mat& emb = impl_->w.text_emb;
  const Mat& pos = impl_->w.text_pos;
  for (std::size_t t = 0; t < T; ++t) {
    float* dst = tokens.data() + t * vl;
    if (t < ids.size()) {
      const float* e = emb.col(ids[t]).data();
      const float* p = pos.col(static_cast<Eigen::Index>(t)).data();
      for (std::size_t j = 0; j < vl; ++j)
        dst[j] = e[j] + p[j];
    } else {
      std::fill_n(dst, vl, 0.0f);
    }
    is_image[t] = 0;
    valid[t] = t < ids.size() ? 1 : 0;
  }
  return EncoderStatus::kOk;
}

EncoderStatus VisionEncoder::encodeImages(std::span<const std::span<const float>> images,
                                          std::span<float> tokens, std::span<std::uint8_t> is_image,
                                          std::span<std::uint8_t> valid) noexcept {
  // allocation-free
  const EncoderDims& d = impl_->dims;
  const std::size_t n = images.size();
  if (n < 1 || n > static_cast<std::size_t>(impl_->max_cameras)) {
    return EncoderStatus::kBadCameraCount;
  }
  const auto s = static_cast<std::size_t>(d.image_size);
  for (const auto& img : images) {
    if (img.size() != 3 * s * s || img.data() == nullptr) return EncoderStatus::kBadImageSize;
  }
  const std::size_t rows = n * static_cast<std::size_t>(d.image_tokens);
  if (tokens.size() != rows * static_cast<std::size_t>(d.vl_dim) || is_image.size() != rows ||
      valid.size() != rows) {
    return EncoderStatus::kBadOutputShape;
  }
  for (const auto& img : images) {
    // NaN would spread through attention into every token of the camera.
    bool finite = true;
    for (float v : img)
      finite &= std::isfinite(v);
    if (!finite) return EncoderStatus::kNonFiniteImage;
  }
  impl_->forwardImages(images, tokens);
  std::fill(is_image.begin(), is_image.end(), std::uint8_t{1});
  std::fill(valid.begin(), valid.end(), std::uint8_t{1});
  return EncoderStatus::kOk;
}

EncoderStatus VisionEncoder::encode(std::span<const std::span<const float>> images,
                                    std::span<const std::int32_t> text_ids, std::span<float> tokens,
                                    std::span<std::uint8_t> is_image,
                                    std::span<std::uint8_t> valid) noexcept {
  // allocation-free
  const EncoderDims& d = impl_->dims;
  const std::size_t n = images.size();
  if (n < 1 || n > static_cast<std::size_t>(impl_->max_cameras)) {
    return EncoderStatus::kBadCameraCount;
  }
  const auto rows_img = n * static_cast<std::size_t>(d.image_tokens);
  const auto rows = rows_img + static_cast<std::size_t>(d.max_text_tokens);
  const auto vl = static_cast<std::size_t>(d.vl_dim);
  if (tokens.size() != rows * vl || is_image.size() != rows || valid.size() != rows) {
    return EncoderStatus::kBadOutputShape;
  }
  // Validate the text first so that an error leaves every output untouched.
  if (text_ids.size() > static_cast<std::size_t>(d.max_text_tokens)) {
    return EncoderStatus::kTooManyTextTokens;
  }
  for (std::int32_t id : text_ids) {
    if (id < 1 || id >= static_cast<std::int32_t>(d.vocab.size())) return EncoderStatus::kBadTextId;
  }
  const EncoderStatus st = encodeImages(images, tokens.first(rows_img * vl),
                                        is_image.first(rows_img), valid.first(rows_img));
  if (st != EncoderStatus::kOk) return st;
  return encodeText(text_ids, tokens.subspan(rows_img * vl), is_image.subspan(rows_img),
                    valid.subspan(rows_img));
}

}  // namespace drift::vision
