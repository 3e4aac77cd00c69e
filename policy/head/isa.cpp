#include "policy/head/isa.hpp"

#include <cstdlib>
#include <cstring>

namespace drift::policy {

const char* isaName(Isa isa) noexcept {
  switch (isa) {
    case Isa::kBaseline:
      return "baseline";
    case Isa::kAvx2:
      return "avx2";
    case Isa::kAvx512:
      return "avx512";
    case Isa::kAvx512Bf16:
      return "avx512_bf16";
  }
  return "?";
}

Isa detectedIsa() noexcept {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) {
    return __builtin_cpu_supports("avx512bf16") ? Isa::kAvx512Bf16 : Isa::kAvx512;
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::kAvx2;
  return Isa::kBaseline;
}

namespace {

IsaChoice choose() {
  IsaChoice c{detectedIsa(), detectedIsa(), false, {}};
  const char* env = std::getenv("DRIFT_ISA");  // read once, before any worker thread uses it
  if (env == nullptr || *env == '\0') return c;
  Isa want{};
  if (std::strcmp(env, "baseline") == 0) {
    want = Isa::kBaseline;
  } else if (std::strcmp(env, "avx2") == 0) {
    want = Isa::kAvx2;
  } else if (std::strcmp(env, "avx512") == 0) {
    want = Isa::kAvx512;
  } else if (std::strcmp(env, "avx512_bf16") == 0) {
    want = Isa::kAvx512Bf16;
  } else {
    c.note =
        std::string("DRIFT_ISA=") + env + " is not baseline, avx2, avx512 or avx512_bf16: ignored";
    return c;
  }
  c.forced = true;
  if (static_cast<int>(want) > static_cast<int>(c.detected)) {
    c.note = std::string("DRIFT_ISA=") + env + " is not supported by this CPU";
    return c;
  }
  c.isa = want;
  return c;
}

}  // namespace

const IsaChoice& isaChoice() {
  static const IsaChoice choice = choose();
  return choice;
}

std::string describeIsa() {
  const IsaChoice& c = isaChoice();
  std::string s = std::string(isaName(c.isa)) + " (cpu: " + isaName(c.detected);
  if (c.forced) {
    s += ", forced by DRIFT_ISA";
  } else if (c.note.empty()) {
    s += ", DRIFT_ISA unset";
  }
  s += ")";
  if (!c.note.empty()) s += "; " + c.note;
  return s;
}

}  // namespace drift::policy
