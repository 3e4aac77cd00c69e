#pragma once
// The DrifOv head configuration, read from the weight file's __metadata__ (never hard-coded),
// and the list of tensors (names and shapes) that configuration requires. The names are
// defined by tools/reference/drifov_reference.py.

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::policy {

struct HeadConfig {
  int n_blocks = 0;
  int d_model = 0;
  int n_heads = 0;
  int ffn_dim = 0;
  int horizon = 0;
  int max_state_dim = 0;
  int max_action_dim = 0;
  int vl_dim = 0;
  int n_embodiments = 0;
  int state_hidden = 0;
  int decoder_hidden = 0;
  bool prefix_conditioning = true;
  float ln_eps = 1e-5f;
  // The largest execution offset (delay, in action steps) it was trained for; -1 = the file
  // does not say (an export from before the field: the worker falls back, docs/inference.md).
  int max_offset_steps = -1;

  int headDim() const { return d_model / n_heads; }
  int tokens() const { return 1 + horizon; }  // the state token plus H action queries
};

inline constexpr const char* kHeadFormat = "drifov-head-v1";

// Parses and validates the metadata map; `what` names the file in errors.
Result<HeadConfig> parseHeadConfig(const std::map<std::string, std::string>& metadata,
                                   const std::string& what);

// Every tensor name the configuration requires, with its shape.
std::map<std::string, std::vector<std::size_t>> expectedTensors(const HeadConfig& c);

class SafetensorsFile;
// The file holds exactly the tensors of `c` with the right shapes; the error names the
// first missing, unexpected or mis-shaped tensor.
Result<void> checkHeadTensors(const SafetensorsFile& file, const HeadConfig& c);

}  // namespace drift::policy
