// libFuzzer target: the safetensors loader, its JSON header parser and the head-config
// checks on arbitrary bytes. Built and run by run_safetensors_fuzz.sh.
#include <cstddef>
#include <cstdint>
#include <span>

#include "policy/head/head_config.hpp"
#include "policy/head/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace drift::policy;
  auto f = SafetensorsFile::fromBytes(
      std::span<const std::byte>(reinterpret_cast<const std::byte*>(data), size), "fuzz");
  if (!f) return 0;
  // Every accepted tensor must be readable within the image: conversions touch each byte.
  for (const auto& [name, t] : f->tensors()) {
    if (t.numel > (1u << 20)) continue;
    auto v = f->readAllF32(t);
    if (!v) __builtin_trap();  // validated offsets must never fail to read
  }
  auto cfg = parseHeadConfig(f->metadata(), "fuzz");
  if (cfg) (void)checkHeadTensors(*f, *cfg);
  return 0;
}
