#pragma once
// The built-in vision encoder (issue 8, `policy.features: builtin`): a small ViT-style
// feature extractor for CPU-only deployment and CI that turns preprocessed camera frames and
// the task instruction into the VL tokens the DrifOv head consumes. The PyTorch reference
// tools/reference/vision_encoder.py defines the architecture, the tensor names and the
// tokenizer; docs/vision_encoder.md describes them. Tested against it to 1e-4.
//
// Output layout, S = n_cameras * image_tokens + max_text_tokens rows of vl_dim floats:
// camera 0's image tokens, camera 1's, ..., then max_text_tokens text tokens of which the
// first n (the instruction's words) are valid and the rest are zero padding.
//
// Thread contract: encode()/encodeImages() by one thread at a time (the inference thread;
// they use the encoder's buffers and workers). tokenize(), encodeText() and preprocessRgb8()
// only read the weights and the config, so they may run on any thread, also concurrently
// with encode() (e.g. preprocessing in a camera thread).

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.hpp"

namespace drift::vision {

// The model's sizes, read from the weight file's metadata.
struct EncoderDims {
  int image_size = 0;  // frames are [3, image_size, image_size]
  int patch = 0;       // patch side; image_size % patch == 0
  int d_model = 0;
  int n_blocks = 0;
  int n_heads = 0;
  int ffn_dim = 0;
  int image_tokens = 0;  // per camera: the (image_size / patch)^2 grid pooled to k x k
  int vl_dim = 0;        // token width (the head's vl_dim)
  int max_text_tokens = 0;
  int max_cameras = 0;  // camera embeddings in the file
  float ln_eps = 1e-5f;
  std::array<float, 3> mean{};  // RGB, applied by preprocessing: (v / 255 - mean) / std
  std::array<float, 3> std{};
  std::vector<std::string> vocab;  // [0] = "<pad>", [1] = "<unk>"
};

enum class EncoderStatus {
  kOk = 0,
  kBadCameraCount,     // no camera, or more than the max_cameras given to load()
  kBadImageSize,       // an image span is not 3 * image_size * image_size floats
  kNonFiniteImage,     // NaN or infinity in an image
  kTooManyTextTokens,  // more than max_text_tokens ids
  kBadTextId,          // an id outside [1, vocab size) (<pad> is not a word)
  kBadOutputShape,     // tokens / is_image / valid are not [S, vl_dim] / [S] / [S]
};

// A static, human-readable explanation of a status (no allocation).
const char* encoderStatusMessage(EncoderStatus s) noexcept;

class VisionEncoder {
 public:
  // Reads the weights (F32/BF16/F16 -> f32) and checks every tensor against the metadata
  // config (errors name the file and the tensor or key), sizes every buffer for up to
  // max_cameras frames per call and starts `threads` intra-op workers, worker i pinned to
  // cpus[i % cpus.size()] (unpinned if empty).
  static Result<VisionEncoder> load(const std::string& path, int max_cameras, int threads = 1,
                                    const std::vector<int>& cpus = {});

  VisionEncoder(VisionEncoder&&) noexcept;
  VisionEncoder& operator=(VisionEncoder&&) noexcept;
  ~VisionEncoder();

  const EncoderDims& dims() const noexcept;
  int maxCameras() const noexcept;  // as given to load()
  // n_cameras * image_tokens + max_text_tokens
  int outputTokens(int n_cameras) const noexcept;

  // Word ids of an instruction (see tokenizer.hpp), at most max_text_tokens. Setup or on an
  // instruction change; the span overload is allocation-free and returns the count. RT-safe
  // (span overload only).
  std::vector<std::int32_t> tokenize(std::string_view instruction) const;
  int tokenize(std::string_view instruction, std::span<std::int32_t> ids) const noexcept;

  // uint8 RGB [image_size, image_size, 3] (row-major, HWC) -> normalized CHW float
  // [3, image_size, image_size] with the file's mean/std, as the reference's preprocess().
  // Returns kBadImageSize on wrong sizes. RT-safe.
  EncoderStatus preprocessRgb8(std::span<const std::uint8_t> rgb_hwc,
                               std::span<float> chw) const noexcept;

  // All tokens: images[c] is camera c's normalized CHW frame; tokens [S, vl_dim] row-major,
  // is_image [S], valid [S] with S = outputTokens(images.size()). On an error status the
  // outputs are left untouched. Allocation-free after load; noexcept. RT-safe.
  EncoderStatus encode(std::span<const std::span<const float>> images,
                       std::span<const std::int32_t> text_ids, std::span<float> tokens,
                       std::span<std::uint8_t> is_image, std::span<std::uint8_t> valid) noexcept;

  // The two halves of encode(), for a caller that caches the text tokens (they change only
  // with the instruction): encodeImages() writes the first n_cameras * image_tokens rows,
  // encodeText() the max_text_tokens text rows (spans sized for exactly those rows).
  // encode() == encodeImages() on the first rows + encodeText() on the rest. RT-safe.
  EncoderStatus encodeImages(std::span<const std::span<const float>> images,
                             std::span<float> tokens, std::span<std::uint8_t> is_image,
                             std::span<std::uint8_t> valid) noexcept;
  EncoderStatus encodeText(std::span<const std::int32_t> text_ids, std::span<float> tokens,
                           std::span<std::uint8_t> is_image,
                           std::span<std::uint8_t> valid) const noexcept;

  struct Impl;

 private:
  explicit VisionEncoder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace drift::vision
