#pragma once
// The cache-line size every shared structure is aligned to (x86-64 and the common ARM64 cores).
// It is part of the shm byte layouts (docs/queue.md, docs/vision_boards.md): changing it changes
// those layouts, so it is a constant, not std::hardware_destructive_interference_size.

#include <cstddef>

namespace drift::base {

inline constexpr size_t kCacheLine = 64;

}  // namespace drift::base
