#pragma once
// Fixed capacities shared by the config, the HAL contract and the shm layouts. They are part of
// the shm byte layout (docs/queue.md): the state block holds kMaxJoints entries per array.

#include <cstdint>

namespace drift::base {

inline constexpr uint32_t kMaxJoints = 64;  // fixed capacity of state/command arrays

}  // namespace drift::base
