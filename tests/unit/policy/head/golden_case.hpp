#pragma once
// A golden case written by tools/reference/make_goldens.py: the request in physical units
// and the PyTorch reference's expected chunk.

#include <cstdint>
#include <string>
#include <vector>

#include "base/result.hpp"
#include "policy/head/drifov_head.hpp"

namespace drift::policy::test {

std::string goldenDir();

struct GoldenCase {
  std::string name;
  std::string model_path;  // weights the case was computed with
  std::vector<float> vl;
  std::vector<std::uint8_t> is_image;
  std::vector<std::uint8_t> vl_valid;
  std::vector<float> state;
  std::vector<float> prefix;
  std::vector<std::uint8_t> prefix_mask;
  std::vector<float> expected;  // [H, action_dim]
  int prefix_len = 0;
  int offset = 0;
  int embodiment = 0;

  HeadRequest request(std::uint64_t feature_seq) const;
};

Result<GoldenCase> loadGoldenCase(const std::string& name);
std::vector<std::string> goldenCaseNames();
HeadLoadOptions goldenLoadOptions(const std::string& model_path, int embodiment, int threads);

}  // namespace drift::policy::test
