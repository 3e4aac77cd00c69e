#include "golden_case.hpp"

#include <fstream>

#include "policy/head/safetensors.hpp"

namespace drift::policy::test {

std::string goldenDir() {
  return DRIFT_HEAD_GOLDEN_DIR;
}

std::vector<std::string> goldenCaseNames() {
  std::ifstream f(goldenDir() + "/cases.txt");
  std::vector<std::string> names;
  for (std::string line; std::getline(f, line);) {
    if (!line.empty()) names.push_back(line);
  }
  return names;
}

namespace {
std::vector<std::uint8_t> toMask(const std::vector<float>& v) {
  std::vector<std::uint8_t> m(v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    m[i] = v[i] != 0.0f ? 1 : 0;
  return m;
}
}  // namespace

Result<GoldenCase> loadGoldenCase(const std::string& name) {
  const std::string path = goldenDir() + "/case_" + name + ".safetensors";
  auto f = SafetensorsFile::open(path);
  if (!f) return makeError(f.error());
  GoldenCase c;
  c.name = name;
  auto get = [&](const char* t, std::vector<float>& dst) -> bool {
    const TensorInfo* info = f->find(t);
    if (!info) return false;
    auto v = f->readAllF32(*info);
    if (!v) return false;
    dst = std::move(v.value());
    return true;
  };
  std::vector<float> is_image, valid, mask;
  if (!get("vl", c.vl) || !get("is_image", is_image) || !get("vl_valid", valid) ||
      !get("state", c.state) || !get("prefix", c.prefix) || !get("prefix_mask", mask) ||
      !get("expected", c.expected)) {
    return makeError(path + ": golden case lacks a tensor");
  }
  c.is_image = toMask(is_image);
  c.vl_valid = toMask(valid);
  c.prefix_mask = toMask(mask);
  const auto& md = f->metadata();
  c.prefix_len = std::stoi(md.at("L"));
  c.offset = std::stoi(md.at("offset"));
  c.embodiment = std::stoi(md.at("embodiment"));
  c.model_path = goldenDir() + "/" + md.at("model");
  return c;
}

HeadRequest GoldenCase::request(std::uint64_t feature_seq) const {
  HeadRequest r;
  r.vl_tokens = vl;
  r.is_image = is_image;
  r.token_valid = vl_valid;
  r.feature_seq = feature_seq;
  r.state = state;
  r.prefix = prefix;
  r.prefix_mask = prefix_mask;
  r.prefix_len = prefix_len;
  r.offset = offset;
  return r;
}

HeadLoadOptions goldenLoadOptions(const std::string& model_path, int embodiment, int threads) {
  HeadLoadOptions o;
  o.weights_path = model_path;
  o.stats_path = goldenDir() + "/stats.json";
  o.embodiment_id = embodiment;
  o.threads = threads;
  o.max_vl_tokens = 64;
  return o;
}

}  // namespace drift::policy::test
