#pragma once
// Shared helpers for the chunk queue tests: an anonymous segment and a recognisable row pattern.

#include <vector>

#include "rt/chunk_queue.hpp"
#include "rt/shm_segment.hpp"

namespace drift::rt::test {

inline SegmentSpec smallSpec(uint32_t h = 8, uint32_t d = 3, uint32_t cap = 4) {
  SegmentSpec s;
  s.horizon = h;
  s.dims = d;
  s.capacity = cap;
  s.joints = d;
  return s;
}

// Row i, coordinate j of chunk `tag`: exactly representable in float for tag < 4096.
inline float pattern(uint64_t tag, uint32_t i, uint32_t j) {
  return static_cast<float>(tag % 4096) + 0.25f * static_cast<float>(i) +
         0.0625f * static_cast<float>(j);
}

inline std::vector<float> patternRows(uint64_t tag, uint32_t rows, uint32_t dims) {
  std::vector<float> v(static_cast<size_t>(rows) * dims);
  for (uint32_t i = 0; i < rows; ++i) {
    for (uint32_t j = 0; j < dims; ++j)
      v[static_cast<size_t>(i) * dims + j] = pattern(tag, i, j);
  }
  return v;
}

inline ChunkMeta meta(int64_t start, int64_t obs = -1, uint32_t prefix = 0, uint32_t offset = 0) {
  ChunkMeta m;
  m.start_step = start;
  m.obs_step = obs < 0 ? start : obs;
  m.prefix_len = prefix;
  m.exec_offset = offset;
  return m;
}

}  // namespace drift::rt::test
