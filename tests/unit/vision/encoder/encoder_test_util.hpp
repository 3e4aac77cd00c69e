#pragma once
// Shared by the encoder tests: the committed goldens of tools/reference/make_demo_encoder.py,
// the golden images (hash_image() of tools/reference/vision_encoder.py, bit for bit) and a
// small safetensors writer for the load-error cases.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::vision::test {

std::string goldenDir();  // tools/reference/goldens/vision_encoder
std::string demoModel();  // models/vision-demo/encoder.safetensors

// Deterministic pseudo-random uint8 RGB [size, size, 3].
std::vector<std::uint8_t> hashImage(int cam, int size, int seed);

struct EncoderCase {
  std::string name;
  std::string model_path;
  std::string instruction;
  int cameras = 0;
  int seed = 0;
  std::vector<std::int32_t> text_ids;  // as tokenized by the reference
  std::vector<float> tokens;           // [S, vl_dim]
  std::vector<std::uint8_t> is_image;  // [S]
  std::vector<std::uint8_t> valid;     // [S]
};
Result<EncoderCase> loadEncoderCase(const std::string& name);
std::vector<std::string> encoderCaseNames();  // every case_*.safetensors

struct RawTensor {
  std::vector<std::size_t> shape;
  std::vector<float> data;  // written as F32
};
using RawTensors = std::map<std::string, RawTensor>;
// Every tensor of a safetensors file as f32, and its metadata.
Result<RawTensors> readAllTensors(const std::string& path,
                                  std::map<std::string, std::string>* metadata);
// Writes F32 safetensors (JSON-escaped metadata values).
void writeSafetensors(const std::string& path, const RawTensors& tensors,
                      const std::map<std::string, std::string>& metadata);

}  // namespace drift::vision::test
