// The safetensors reader on well-formed and malformed images, and the head-weight checks
// (missing, unexpected, mis-shaped tensors) against a tiny config.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "policy/head/head_config.hpp"
#include "policy/head/safetensors.hpp"

namespace drift::policy {
namespace {

std::vector<std::byte> image(const std::string& header, std::size_t data_bytes,
                             std::uint64_t declared_len = UINT64_MAX) {
  const std::uint64_t len = declared_len == UINT64_MAX ? header.size() : declared_len;
  std::vector<std::byte> out(8 + header.size() + data_bytes, std::byte{0});
  for (int i = 0; i < 8; ++i)
    out[static_cast<std::size_t>(i)] = std::byte((len >> (8 * i)) & 0xFF);
  std::transform(header.begin(), header.end(), out.begin() + 8,
                 [](char c) { return static_cast<std::byte>(c); });
  return out;
}

Result<SafetensorsFile> parse(const std::vector<std::byte>& b) {
  return SafetensorsFile::fromBytes(b, "test.safetensors");
}

void expectError(const std::vector<std::byte>& b, const std::string& needle) {
  auto r = parse(b);
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << needle;
  EXPECT_NE(r.error().find(needle), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("test.safetensors"), std::string::npos) << r.error();
}

TEST(Safetensors, ReadsF32Bf16F16AndMetadata) {
  const std::string h =
      R"({"__metadata__":{"k":"v"},"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
      R"("b":{"dtype":"BF16","shape":[2],"data_offsets":[8,12]},)"
      R"("c":{"dtype":"F16","shape":[1,3],"data_offsets":[12,18]},)"
      R"("e":{"dtype":"F32","shape":[0,4],"data_offsets":[18,18]}})";
  auto b = image(h, 18);
  std::byte* d = b.data() + 8 + h.size();
  const float a[2] = {1.5f, -2.25f};
  std::memcpy(d, a, 8);
  const std::uint16_t bf[2] = {0x3FC0, 0xC010};          // 1.5, -2.25
  const std::uint16_t hf[3] = {0x3E00, 0x0001, 0xFC00};  // 1.5, 2^-24 (subnormal), -inf
  std::memcpy(d + 8, bf, 4);
  std::memcpy(d + 12, hf, 6);
  auto f = parse(b);
  ASSERT_TRUE(f.ok()) << f.error();
  EXPECT_EQ(f->metadata().at("k"), "v");
  ASSERT_EQ(f->tensors().size(), 4u);
  auto va = f->readAllF32(*f->find("a"));
  auto vb = f->readAllF32(*f->find("b"));
  auto vc = f->readAllF32(*f->find("c"));
  ASSERT_TRUE(va.ok() && vb.ok() && vc.ok());
  EXPECT_EQ(va.value(), (std::vector<float>{1.5f, -2.25f}));
  EXPECT_EQ(vb.value(), (std::vector<float>{1.5f, -2.25f}));
  EXPECT_EQ(vc.value()[0], 1.5f);
  EXPECT_EQ(vc.value()[1], std::ldexp(1.0f, -24));
  EXPECT_TRUE(std::isinf(vc.value()[2]) && vc.value()[2] < 0);
  EXPECT_EQ(f->find("e")->numel, 0u);
  EXPECT_TRUE(std::isnan(f16ToF32(0x7E00)));
  EXPECT_EQ(f16ToF32(0x7BFF), 65504.0f);
  EXPECT_EQ(bf16ToF32(0x7F80), INFINITY);
}

TEST(Safetensors, TruncatedFiles) {
  expectError({}, "truncated");
  expectError(std::vector<std::byte>(5), "truncated");
  const std::string h = R"({"a":{"dtype":"F32","shape":[4],"data_offsets":[0,16]}})";
  auto b = image(h, 16);
  b.resize(b.size() - 4);  // data cut short
  expectError(b, "past the end");
  expectError(image(h, 16, h.size() + 100), "truncated: header length");
  expectError(image(h, 16, 1ull << 40), "exceeds the 100 MB limit");
}

TEST(Safetensors, BadHeaderJson) {
  expectError(image("{\"a\":", 0), "invalid JSON");
  expectError(image("[1,2]", 0), "not a JSON object");
  expectError(image("{\"a\":1} x", 0), "trailing characters");
  expectError(image(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"a":{}})", 4),
              "duplicate key");
  expectError(image(std::string(200, '[') + std::string(200, ']'), 0), "nesting");
  expectError(image("{\"a\":\"\x01\"}", 0), "control character");
  expectError(image(R"({"__metadata__":{"k":1}})", 0), "__metadata__ value");
}

TEST(Safetensors, BadEntries) {
  expectError(image(R"({"w":{"dtype":"F32","shape":[2],"data_offsets":[0,16]}})", 16),
              "tensor 'w': 16 bytes for shape [2]");
  expectError(image(R"({"w":{"dtype":"I64","shape":[2],"data_offsets":[0,16]}})", 16),
              "tensor 'w': unsupported dtype I64");
  expectError(image(R"({"w":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 4),
              "tensor 'w': shape entries");
  expectError(image(R"({"w":{"dtype":"F32","shape":[1.5],"data_offsets":[0,4]}})", 4),
              "tensor 'w': shape entries");
  expectError(image(R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[4,0]}})", 4),
              "tensor 'w': data_offsets begin 4 > end 0");
  expectError(image(R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[0]}})", 4),
              "tensor 'w': \"data_offsets\"");
  expectError(image(R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":1}})", 4),
              "tensor 'w': unknown field");
  expectError(image(R"({"w":{"shape":[1],"data_offsets":[0,4]}})", 4), "tensor 'w': missing");
  expectError(image(R"({"w":{"dtype":"F32","shape":[4294967296,4294967296,4294967296],)"
                    R"("data_offsets":[0,4]}})",
                    4),
              "tensor 'w': shape product overflows");
  expectError(
      image(R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[0,18446744073709551616]}})", 4),
      "tensor 'w': data_offsets must be integers");
}

TEST(Safetensors, OverlappingOffsets) {
  expectError(image(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                    R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                    12),
              "overlaps");
}

TEST(Safetensors, MissingFileNamesThePath) {
  auto r = SafetensorsFile::open("/nonexistent/head.safetensors");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/head.safetensors"), std::string::npos);
}

// --- head weights against a config -------------------------------------------------------

std::map<std::string, std::string> tinyMetadata(bool cond) {
  return {{"format", kHeadFormat},
          {"n_blocks", "1"},
          {"d_model", "8"},
          {"n_heads", "2"},
          {"ffn_dim", "16"},
          {"horizon", "3"},
          {"max_state_dim", "4"},
          {"max_action_dim", "4"},
          {"vl_dim", "6"},
          {"n_embodiments", "2"},
          {"state_hidden", "5"},
          {"decoder_hidden", "7"},
          {"prefix_conditioning", cond ? "1" : "0"},
          {"ln_eps", "1e-05"}};
}

// A safetensors image holding `tensors` (F32 zeros) and `md`.
std::vector<std::byte> weightImage(const std::map<std::string, std::vector<std::size_t>>& tensors,
                                   const std::map<std::string, std::string>& md,
                                   const std::string& dtype = "F32") {
  std::string h = "{\"__metadata__\":{";
  bool first = true;
  for (const auto& [k, v] : md) {
    h += (first ? "" : ",") + ("\"" + k + "\":\"" + v + "\"");
    first = false;
  }
  h += "}";
  std::size_t off = 0;
  for (const auto& [name, shape] : tensors) {
    std::size_t n = 1;
    std::string s;
    for (std::size_t i = 0; i < shape.size(); ++i) {
      n *= shape[i];
      s += (i ? "," : "") + std::to_string(shape[i]);
    }
    const std::size_t bytes = n * (dtype == "F32" ? 4 : 2);
    h += ",\"" + name + "\":{\"dtype\":\"" + dtype + "\",\"shape\":[" + s + "],\"data_offsets\":[" +
         std::to_string(off) + "," + std::to_string(off + bytes) + "]}";
    off += bytes;
  }
  h += "}";
  return image(h, off);
}

Result<void> checkTiny(const std::vector<std::byte>& b) {
  auto f = parse(b);
  if (!f) return makeError(f.error());
  auto cfg = parseHeadConfig(f->metadata(), f->path());
  if (!cfg) return makeError(cfg.error());
  return checkHeadTensors(*f, *cfg);
}

TEST(HeadWeightsFile, AcceptsCompleteFileInAnyFloatDtype) {
  for (bool cond : {true, false}) {
    auto md = tinyMetadata(cond);
    HeadConfig cfg = parseHeadConfig(md, "x").value();
    for (const char* dt : {"F32", "BF16", "F16"}) {
      auto w = checkTiny(weightImage(expectedTensors(cfg), md, dt));
      EXPECT_TRUE(w.ok()) << w.error();
    }
  }
}

TEST(HeadWeightsFile, MissingExtraAndMisShapedTensorsAreNamed) {
  auto md = tinyMetadata(true);
  const HeadConfig cfg = parseHeadConfig(md, "x").value();
  auto t = expectedTensors(cfg);

  auto missing = t;
  missing.erase("blocks.0.ffn.fc2.bias");
  auto r = checkTiny(weightImage(missing, md));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("missing tensor 'blocks.0.ffn.fc2.bias'"), std::string::npos)
      << r.error();

  auto extra = t;
  extra["blocks.0.ffn.fc3.weight"] = {2, 2};
  r = checkTiny(weightImage(extra, md));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("unexpected tensor 'blocks.0.ffn.fc3.weight'"), std::string::npos)
      << r.error();

  auto shaped = t;
  shaped["decoder.l1.w"] = {2, 8, 6};
  r = checkTiny(weightImage(shaped, md));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("tensor 'decoder.l1.w' has shape [2, 8, 6]"), std::string::npos)
      << r.error();

  // An unconditioned config must not accept prefix modules.
  auto md_uncond = tinyMetadata(false);
  r = checkTiny(weightImage(t, md_uncond));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("unexpected tensor"), std::string::npos) << r.error();
}

TEST(HeadWeightsFile, NonFiniteWeightsAreRefusedNamingTheTensor) {
  auto md = tinyMetadata(true);
  const HeadConfig cfg = parseHeadConfig(md, "x").value();
  const auto t = expectedTensors(cfg);
  // weightImage lays the tensors out in name order after the header.
  const std::string target = "blocks.0.ffn.fc2.weight";
  std::size_t data_bytes = 0, at = 0;
  for (const auto& [name, shape] : t) {
    std::size_t n = 1;
    for (std::size_t d : shape)
      n *= d;
    if (name == target) at = data_bytes;
    data_bytes += n * 4;
  }
  for (const float bad : {std::nanf(""), INFINITY, -INFINITY}) {
    auto img = weightImage(t, md);
    const std::size_t data_start = img.size() - data_bytes;
    std::memcpy(img.data() + data_start + at + 3 * 4, &bad, 4);  // element 3
    auto r = checkTiny(img);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().find("tensor '" + target + "' holds a non-finite value"), std::string::npos)
        << r.error();
    EXPECT_NE(r.error().find("at element 3"), std::string::npos) << r.error();
  }
}

TEST(HeadWeightsFile, BadMetadataIsNamed) {
  auto md = tinyMetadata(true);
  md["d_model"] = "9";  // not divisible by 2 heads
  auto cfg = parseHeadConfig(md, "w.safetensors");
  ASSERT_FALSE(cfg.ok());
  EXPECT_NE(cfg.error().find("divisible"), std::string::npos);
  md = tinyMetadata(true);
  md.erase("horizon");
  cfg = parseHeadConfig(md, "w.safetensors");
  ASSERT_FALSE(cfg.ok());
  EXPECT_NE(cfg.error().find("\"horizon\""), std::string::npos);
  md = tinyMetadata(true);
  md["n_blocks"] = "12x";
  EXPECT_FALSE(parseHeadConfig(md, "w").ok());
  md = tinyMetadata(true);
  md["format"] = "other";
  EXPECT_FALSE(parseHeadConfig(md, "w").ok());
}

}  // namespace
}  // namespace drift::policy
