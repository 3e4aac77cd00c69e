#pragma once
// Which instruction set the head's (and encoder's) GEMM kernels use, chosen at run time.
//
// The release build is baseline x86-64 so that one binary runs on any x86-64 CPU; only the
// packed GEMM kernels (packed_gemm_avx2.cpp, packed_gemm_avx512.cpp) are compiled for wider
// ISAs, as functions with target attributes that use no Eigen or other inline template code
// (an Eigen template instantiated with AVX-512 in one TU and SSE2 in another would be one
// symbol with two bodies: the linker keeps either, and a baseline CPU could run the AVX-512
// one). The rest of the head's Eigen code is baseline.
//
// DRIFT_ISA=baseline|avx2|avx512|avx512_bf16 forces a path (tests run the parity cases on
// each); a path the CPU lacks falls back to the best it has, and the choice says so. The
// paths are ordered: avx512_bf16 is avx512 plus VDPBF16PS for heads loaded as bf16 (an FP32
// head runs the same kernels on avx512 and avx512_bf16).

#include <string>

namespace drift::policy {

enum class Isa { kBaseline, kAvx2, kAvx512, kAvx512Bf16 };

const char* isaName(Isa isa) noexcept;

// The widest kernel ISA this CPU supports (cpuid through __builtin_cpu_supports).
Isa detectedIsa() noexcept;

struct IsaChoice {
  Isa isa;           // the path the kernels take
  Isa detected;      // what the CPU supports
  bool forced;       // DRIFT_ISA was set to a known value
  std::string note;  // why isa differs from the request, empty when it does not
};

// Decided once, on first call (thread-safe), from the CPU and DRIFT_ISA.
const IsaChoice& isaChoice();

inline Isa activeIsa() {
  return isaChoice().isa;
}

// Whether linear layers take the packed kernels (packed_gemm.hpp): avx2 or wider.
inline bool packedGemmEnabled() {
  return activeIsa() != Isa::kBaseline;
}

// Whether a head loaded as bf16 multiplies with VDPBF16PS (otherwise: FP32 kernels on the
// bf16-rounded weights).
inline bool bf16DotEnabled() {
  return activeIsa() == Isa::kAvx512Bf16;
}

// One line for the start-up log, e.g. "avx512 (cpu: avx512, DRIFT_ISA unset)".
std::string describeIsa();

}  // namespace drift::policy
