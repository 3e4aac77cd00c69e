#include "tools/dds_backbone/backbone_features.hpp"

namespace drift::tools {

bool computeFeatures(std::span<const FrameView> frames, std::string_view instruction,
                     uint32_t tokens, uint32_t dim, float* data, uint8_t* is_image,
                     uint8_t* valid) {
  const uint32_t cams = static_cast<uint32_t>(frames.size());
  if (cams == 0 || tokens < cams + 1) return false;
  const uint32_t n = (tokens - 1) / cams;
  for (uint32_t c = 0; c < cams; ++c) {
    const FrameView& f = frames[c];
    for (uint32_t k = 0; k < n; ++k) {
      const uint32_t t = c * n + k;
      const uint64_t r0 = uint64_t{k} * f.height / n;
      const uint64_t r1 = uint64_t{k + 1} * f.height / n;
      uint64_t sum[3] = {0, 0, 0};
      for (uint64_t r = r0; r < r1; ++r) {
        const uint8_t* row = f.rgb + r * f.width * 3;
        for (uint32_t x = 0; x < f.width; ++x) {
          sum[0] += row[3 * x];
          sum[1] += row[3 * x + 1];
          sum[2] += row[3 * x + 2];
        }
      }
      const uint64_t count = (r1 - r0) * f.width;
      double mean[3] = {0.0, 0.0, 0.0};
      for (int ch = 0; ch < 3 && count > 0; ++ch)
        mean[ch] = static_cast<double>(sum[ch]) / (static_cast<double>(count) * 255.0);
      for (uint32_t j = 0; j < dim; ++j)
        data[size_t{t} * dim + j] = static_cast<float>(mean[j % 3] + 0.001 * (j / 3));
      is_image[t] = 1;
      valid[t] = count > 0 ? 1 : 0;
    }
  }
  uint64_t h = 14695981039346656037ULL;
  for (const char ch : instruction) {
    h ^= static_cast<uint8_t>(ch);
    h *= 1099511628211ULL;
  }
  for (uint32_t t = cams * n; t < tokens; ++t) {
    const uint32_t u = t - cams * n;
    for (uint32_t j = 0; j < dim; ++j) {
      const uint64_t byte = (h >> ((j + 7 * u) % 57)) & 0xFF;
      data[size_t{t} * dim + j] = static_cast<float>(static_cast<double>(byte) / 255.0);
    }
    is_image[t] = 0;
    valid[t] = instruction.empty() ? 0 : 1;
  }
  return true;
}

}  // namespace drift::tools
