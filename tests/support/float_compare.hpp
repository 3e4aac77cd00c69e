#pragma once
// Comparing float32 results computed elsewhere (PyTorch on the machine that made the goldens,
// another CPU, another kernel path of ours): summation order, FMA contraction and SIMD width
// change the rounding of every dot product, and the change scales with the magnitudes
// involved, not with 1. So a golden comparison is
//     |got - ref| <= rtol * max|ref| + atol,   atol = eps_f32 * reduction,
// where `reduction` is the longest dot product behind a value (its worst-case rounding is
// about reduction * eps relative to the terms, which for these nets are O(1)). Tests pick
// rtol with a one-line reason; the bound must stay far below a real bug's error (a wrong
// layer, bias or mask moves outputs by 1e-2 .. 1 of their scale).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>

namespace drift::test {

inline constexpr float kF32Eps = std::numeric_limits<float>::epsilon();  // 2^-23

struct ScaledTolerance {
  float rtol;             // relative to max |ref| over the compared values
  std::size_t reduction;  // longest dot product behind one value
  float atol() const { return kF32Eps * static_cast<float>(reduction); }
};

struct Closeness {
  float max_err = 0.0f;  // max |got - ref| (inf if a value is not finite)
  float scale = 0.0f;    // max |ref|
  float bound = 0.0f;    // rtol * scale + atol
  std::size_t worst = 0;
};

inline Closeness closeness(std::span<const float> got, std::span<const float> ref,
                           ScaledTolerance tol) {
  Closeness c;
  for (float r : ref)
    c.scale = std::max(c.scale, std::fabs(r));
  c.bound = tol.rtol * c.scale + tol.atol();
  for (std::size_t i = 0; i < std::min(got.size(), ref.size()); ++i) {
    const float e =
        std::isfinite(got[i]) ? std::fabs(got[i] - ref[i]) : std::numeric_limits<float>::infinity();
    if (e > c.max_err) {
      c.max_err = e;
      c.worst = i;
    }
  }
  return c;
}

// EXPECT_TRUE(allCloseScaled(got, ref, {rtol, reduction})) << context;
inline ::testing::AssertionResult allCloseScaled(std::span<const float> got,
                                                 std::span<const float> ref, ScaledTolerance tol) {
  if (got.size() != ref.size())
    return ::testing::AssertionFailure()
           << got.size() << " values vs " << ref.size() << " expected";
  const Closeness c = closeness(got, ref, tol);
  if (c.max_err <= c.bound) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max |got - ref| = " << c.max_err << " at [" << c.worst << "] (got " << got[c.worst]
         << ", ref " << ref[c.worst] << ") exceeds " << tol.rtol << " * max|ref| " << c.scale
         << " + eps * " << tol.reduction << " = " << c.bound;
}

}  // namespace drift::test
