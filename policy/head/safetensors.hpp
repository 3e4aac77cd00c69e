#pragma once
// Reader for the safetensors format (https://huggingface.co/docs/safetensors): an 8-byte
// little-endian header length, a JSON header {name: {dtype, shape, data_offsets}, and an
// optional "__metadata__" string map}, then the raw tensor bytes.
//
// The file is untrusted: the header length, every offset, every shape product and every
// overlap is checked against the file size before a single tensor byte is read, and each
// error names the file and the tensor. Setup-time only.

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::policy {

enum class TensorDtype { kF32, kBF16, kF16 };

const char* dtypeName(TensorDtype d);
std::size_t dtypeSize(TensorDtype d);

struct TensorInfo {
  std::string name;
  TensorDtype dtype = TensorDtype::kF32;
  std::vector<std::size_t> shape;
  std::size_t numel = 0;
  std::size_t begin = 0;  // byte offsets relative to the start of the data section
  std::size_t end = 0;
};

std::string shapeString(const std::vector<std::size_t>& shape);

class SafetensorsFile {
 public:
  // Maps the file read-only; tensors are converted on demand by readF32().
  static Result<SafetensorsFile> open(const std::string& path);
  // Parses an in-memory image (used by the fuzzer and the tests); the bytes are copied.
  static Result<SafetensorsFile> fromBytes(std::span<const std::byte> bytes,
                                           const std::string& name);

  SafetensorsFile(SafetensorsFile&&) noexcept = default;
  SafetensorsFile& operator=(SafetensorsFile&&) noexcept = default;
  ~SafetensorsFile();

  const std::string& path() const { return path_; }
  const std::map<std::string, TensorInfo>& tensors() const { return tensors_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const TensorInfo* find(const std::string& name) const;

  // Converts elements [first, first + count) of `t` (row-major) to f32 in `dst`.
  Result<void> readF32(const TensorInfo& t, std::size_t first, std::size_t count, float* dst) const;
  // The whole tensor as f32.
  Result<std::vector<float>> readAllF32(const TensorInfo& t) const;

 private:
  struct Storage;
  SafetensorsFile() = default;
  Result<void> parseHeader();

  std::string path_;
  std::unique_ptr<Storage> storage_;
  const std::byte* data_ = nullptr;  // start of the data section
  std::size_t data_size_ = 0;
  std::map<std::string, TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

// Checks that `file` holds exactly the tensors of `expected` (name -> shape): a missing,
// mis-shaped or unexpected tensor is an error naming the file and the tensor; `what`
// completes "unexpected tensor 'x' (not part of <what>)".
Result<void> checkTensorSet(const SafetensorsFile& file,
                            const std::map<std::string, std::vector<std::size_t>>& expected,
                            const std::string& what);

// Every value of every tensor is finite; else an error naming the file, the tensor and the
// element. checkTensorSet() ends with it.
Result<void> checkFinite(const SafetensorsFile& file);

// Bit-exact conversions used by readF32 (exposed for tests).
float bf16ToF32(std::uint16_t bits);
float f16ToF32(std::uint16_t bits);

}  // namespace drift::policy
