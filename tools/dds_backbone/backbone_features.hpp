#pragma once
// The stand-in backbone's features: a deterministic, documented function of the images and the
// instruction (docs/dds.md "Features over DDS"), cheap enough for CI and checkable by tests.
//
// C frames (camera order), T tokens, D dim; needs T >= C + 1. n = (T - 1) / C image tokens per
// camera, then T - C*n >= 1 text tokens.
//   image token t = c*n + k (band k of camera c: rows [k*H/n, (k+1)*H/n), all columns):
//     data[t][j] = mean of channel (j mod 3) over the band / 255 + 0.001 * floor(j / 3)
//     is_image 1, valid 1 (valid 0 and means 0 when the band has no rows, n > H)
//   text token t = C*n + u, h = FNV-1a 64 of the instruction bytes:
//     data[t][j] = ((h >> ((j + 7u) mod 57)) & 0xFF) / 255
//     is_image 0, valid 1 (0 when the instruction is empty)
// Means are summed in integers and divided in double; every value is then rounded to float.

#include <cstdint>
#include <span>
#include <string_view>

namespace drift::tools {

struct FrameView {
  uint32_t width = 0;
  uint32_t height = 0;
  const uint8_t* rgb = nullptr;  // u8 RGB HWC
};

// data: T*D floats, is_image / valid: T bytes. False (nothing written) when T < C + 1 or C = 0.
bool computeFeatures(std::span<const FrameView> frames, std::string_view instruction,
                     uint32_t tokens, uint32_t dim, float* data, uint8_t* is_image, uint8_t* valid);

}  // namespace drift::tools
