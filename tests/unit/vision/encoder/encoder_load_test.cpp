// Load errors name the file and the tensor, key or shape at fault; a load never aborts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "encoder_test_util.hpp"
#include "policy/head/strict_json.hpp"
#include "vision/encoder/vision_encoder.hpp"

namespace drift::vision {
namespace {

// The head's strict JSON reader (policy/head/strict_json.hpp).
using policy::parseStrictJson;

class EncoderLoad : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("drift-encoder-load-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    auto t = test::readAllTensors(test::goldenDir() + "/small_k2.safetensors", &md_);
    ASSERT_TRUE(t.ok()) << t.error();
    tensors_ = std::move(*t);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes a variant of small_k2 and returns the load error ("ok" if it loads).
  std::string loadError(const test::RawTensors& t, const std::map<std::string, std::string>& md,
                        int max_cameras = 1) {
    const std::string path = (dir_ / "variant.safetensors").string();
    test::writeSafetensors(path, t, md);
    auto e = VisionEncoder::load(path, max_cameras);
    return e.ok() ? std::string("ok") : e.error();
  }
  // The metadata with one config key replaced (value is raw JSON) or removed (empty value).
  std::map<std::string, std::string> withConfig(const std::string& key, const std::string& value) {
    auto j = parseStrictJson(md_.at("config"), "config");
    EXPECT_TRUE(j.ok());
    std::string out = "{";
    bool replaced = false;
    for (const auto& [k, v] : j->items()) {
      (void)v;
      std::string raw;
      if (k == key) {
        replaced = true;
        if (value.empty()) continue;
        raw = value;
      } else {
        raw = rawValue(md_.at("config"), k);
      }
      out += (out.size() > 1 ? "," : "") + ("\"" + k + "\":") + raw;
    }
    if (!replaced) out += (out.size() > 1 ? "," : "") + ("\"" + key + "\":") + value;
    auto md = md_;
    md["config"] = out + "}";
    return md;
  }
  // The raw JSON text of a top-level key's value in the compact config string.
  static std::string rawValue(const std::string& cfg, const std::string& key) {
    const std::string pat = "\"" + key + "\":";
    std::size_t b = cfg.find(pat) + pat.size(), e = b;
    int depth = 0;
    bool in_str = false;
    for (; e < cfg.size(); ++e) {
      const char ch = cfg[e];
      if (in_str) {
        if (ch == '\\')
          ++e;
        else if (ch == '"')
          in_str = false;
        continue;
      }
      if (ch == '"')
        in_str = true;
      else if (ch == '[' || ch == '{')
        ++depth;
      else if (ch == ']' || ch == '}') {
        if (depth == 0) break;
        --depth;
      } else if (ch == ',' && depth == 0)
        break;
    }
    return cfg.substr(b, e - b);
  }

  std::filesystem::path dir_;
  test::RawTensors tensors_;
  std::map<std::string, std::string> md_;
};

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST_F(EncoderLoad, RoundTripOfTheUnchangedFileLoads) {
  EXPECT_EQ(loadError(tensors_, md_), "ok");
  EXPECT_EQ(loadError(tensors_, withConfig("vl_dim", rawValue(md_.at("config"), "vl_dim"))), "ok");
}

TEST_F(EncoderLoad, MissingFile) {
  auto e = VisionEncoder::load((dir_ / "nope.safetensors").string(), 1);
  ASSERT_FALSE(e.ok());
  EXPECT_TRUE(has(e.error(), "nope.safetensors")) << e.error();
}

TEST_F(EncoderLoad, NotSafetensors) {
  const std::string path = (dir_ / "garbage.safetensors").string();
  std::ofstream(path) << "this is not a weight file";
  auto e = VisionEncoder::load(path, 1);
  ASSERT_FALSE(e.ok());
  EXPECT_TRUE(has(e.error(), "garbage.safetensors")) << e.error();
}

TEST_F(EncoderLoad, MissingTensor) {
  auto t = tensors_;
  t.erase("blocks.1.mlp.fc2.bias");
  const std::string e = loadError(t, md_);
  EXPECT_TRUE(has(e, "missing tensor 'blocks.1.mlp.fc2.bias'")) << e;
  EXPECT_TRUE(has(e, "variant.safetensors")) << e;
}

TEST_F(EncoderLoad, WrongShape) {
  auto t = tensors_;
  t["blocks.0.attn.qkv.weight"].shape = {32, 96};
  const std::string e = loadError(t, md_);
  EXPECT_TRUE(has(e, "'blocks.0.attn.qkv.weight' has shape [32, 96]")) << e;
  EXPECT_TRUE(has(e, "[96, 32]")) << e;
}

TEST_F(EncoderLoad, VocabularyAndTextTableDisagree) {
  // One more vocab word than text_emb rows: the shape check names text_emb.
  const std::string vocab = rawValue(md_.at("config"), "vocab");
  const std::string e =
      loadError(tensors_, withConfig("vocab", vocab.substr(0, vocab.size() - 1) + ",\"extra\"]"));
  EXPECT_TRUE(has(e, "'text_emb.weight' has shape [7, 16]")) << e;
}

TEST_F(EncoderLoad, UnexpectedTensor) {
  auto t = tensors_;
  t["blocks.2.norm1.weight"] = test::RawTensor{{32}, std::vector<float>(32, 1.0f)};
  const std::string e = loadError(t, md_);
  EXPECT_TRUE(has(e, "unexpected tensor 'blocks.2.norm1.weight'")) << e;
}

TEST_F(EncoderLoad, BadMetadata) {
  auto md = md_;
  md["format"] = "drifov-head-v1";
  EXPECT_TRUE(has(loadError(tensors_, md), "\"format\" must be \"drift-vision-encoder-v1\""));
  md = md_;
  md.erase("config");
  EXPECT_TRUE(has(loadError(tensors_, md), "lacks \"config\""));
  md = md_;
  md["config"] = "{\"image_size\": 32,";
  EXPECT_TRUE(has(loadError(tensors_, md), "config"));
  md["config"] = "[1, 2]";
  EXPECT_TRUE(has(loadError(tensors_, md), "not a JSON object"));
  EXPECT_TRUE(has(loadError(tensors_, {}), "\"format\""));

  EXPECT_TRUE(has(loadError(tensors_, withConfig("d_model", "")), "lacks \"d_model\""));
  EXPECT_TRUE(
      has(loadError(tensors_, withConfig("d_model", "\"32\"")), "\"d_model\" must be a number"));
  EXPECT_TRUE(
      has(loadError(tensors_, withConfig("d_model", "32.5")), "\"d_model\" must be an integer"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("n_heads", "0")), "\"n_heads\""));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("n_heads", "5")), "not divisible by n_heads 5"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("patch", "5")), "not a multiple of patch 5"));
  EXPECT_TRUE(
      has(loadError(tensors_, withConfig("image_tokens", "5")), "image_tokens 5 is not k*k"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("image_tokens", "25")), "image_tokens 25"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("std", "[0.2, 0, 0.3]")), "\"std\" must be 3"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("mean", "[0.2, 0.3]")), "\"mean\" must be 3"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("ln_eps", "0")), "\"ln_eps\""));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("vocab", "[\"<pad>\", 3]")), "strings only"));
  EXPECT_TRUE(
      has(loadError(tensors_, withConfig("vocab", "[\"<unk>\", \"<pad>\"]")), "must start with"));
  EXPECT_TRUE(has(loadError(tensors_, withConfig("colour", "1")), "unknown key \"colour\""));
}

TEST_F(EncoderLoad, BadArguments) {
  EXPECT_TRUE(has(loadError(tensors_, md_, 0), "max_cameras 0 is outside [1, 3]"));
  EXPECT_TRUE(has(loadError(tensors_, md_, 4), "max_cameras 4 is outside [1, 3]"));
  const std::string path = test::goldenDir() + "/small_k2.safetensors";
  auto e = VisionEncoder::load(path, 1, 0);
  ASSERT_FALSE(e.ok());
  EXPECT_TRUE(has(e.error(), "threads")) << e.error();
}

}  // namespace
}  // namespace drift::vision
