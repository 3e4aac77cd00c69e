#pragma once
// Process liveness, for the owner/writer pids stored in shm headers. Non-RT (the comm lookup
// reads procfs); processAlive() itself is one kill(2) and may be called from any thread.

#include <cstdint>
#include <string>

namespace drift::base {

// True when a process with this pid exists (kill(pid, 0) succeeds or fails with EPERM: it
// exists but belongs to another user). pid 0 is never alive (0 means "none" in shm headers).
bool processAlive(uint32_t pid) noexcept;

// The kernel's name of the process (/proc/<pid>/comm: the executable's basename, at most 15
// characters), or "" when the process does not exist or procfs cannot be read.
std::string processName(uint32_t pid);

// True when the process runs the same executable file as this one (/proc/<pid>/exe and
// /proc/self/exe name the same inode). False when it does not, or when that cannot be read
// (another user's process without ptrace access).
bool runsSameExecutable(uint32_t pid);

}  // namespace drift::base
