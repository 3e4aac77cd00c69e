#pragma once
// The encoder's configuration from the weight file's __metadata__ ({"format":
// "drift-vision-encoder-v1", "config": "<JSON object>"}, never hard-coded) and the tensors
// (names and shapes) it requires. Names and keys are defined by
// tools/reference/vision_encoder.py. Setup only.

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "vision/encoder/vision_encoder.hpp"

namespace drift::policy {
class SafetensorsFile;  // policy/head/safetensors.hpp: the head's reader, reused here
}  // namespace drift::policy

namespace drift::vision {

using policy::SafetensorsFile;

inline constexpr const char* kEncoderFormat = "drift-vision-encoder-v1";

// Parses and validates the metadata map; `what` names the file in errors.
Result<EncoderDims> parseEncoderConfig(const std::map<std::string, std::string>& metadata,
                                       const std::string& what);

inline int encoderGrid(const EncoderDims& d) {
  return d.image_size / d.patch;
}
int encoderPoolSide(const EncoderDims& d);  // k with k * k == image_tokens

// Every tensor name the configuration requires, with its shape.
std::map<std::string, std::vector<std::size_t>> expectedEncoderTensors(const EncoderDims& d);

// The file holds exactly the tensors of `d` with the right shapes; the error names the
// first missing, unexpected or mis-shaped tensor.
Result<void> checkEncoderTensors(const SafetensorsFile& file, const EncoderDims& d);

}  // namespace drift::vision
