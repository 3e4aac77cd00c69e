#include "encoder_test_util.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "policy/head/safetensors.hpp"
#include "tests/support/test_config.hpp"

namespace drift::vision::test {

// The head's safetensors reader (policy/head/safetensors.hpp).
using policy::SafetensorsFile;

std::string goldenDir() {
  return drift::test::sourceDir() + "/tools/reference/goldens/vision_encoder";
}

std::string demoModel() {
  return drift::test::sourceDir() + "/models/vision-demo/encoder.safetensors";
}

std::vector<std::uint8_t> hashImage(int cam, int size, int seed) {
  const auto n = static_cast<std::uint64_t>(size) * static_cast<std::uint64_t>(size) * 3u;
  const auto off =
      static_cast<std::uint64_t>(cam) * 1000003u + static_cast<std::uint64_t>(seed) * 7919u;
  std::vector<std::uint8_t> img(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    std::uint64_t h = (i + off) * 2654435761u;
    h = (h ^ (h >> 15)) & 0xFFFFFFFFu;
    h = (h * 2246822519u) & 0xFFFFFFFFu;
    img[i] = static_cast<std::uint8_t>((h >> 13) & 255u);
  }
  return img;
}

std::vector<std::string> encoderCaseNames() {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(goldenDir())) {
    const std::string f = e.path().filename().string();
    if (f.rfind("case_", 0) == 0 && e.path().extension() == ".safetensors") {
      names.push_back(f.substr(5, f.size() - 5 - 12));
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

Result<EncoderCase> loadEncoderCase(const std::string& name) {
  const std::string path = goldenDir() + "/case_" + name + ".safetensors";
  std::map<std::string, std::string> md;
  auto t = readAllTensors(path, &md);
  if (!t) return makeError(t.error());
  for (const char* k : {"tokens", "is_image", "valid", "text_ids"}) {
    if (!t->count(k)) return makeError(path + ": golden case lacks " + k);
  }
  EncoderCase c;
  c.name = name;
  c.model_path = drift::test::sourceDir() + "/" + md.at("model");
  c.instruction = md.at("instruction");
  c.cameras = std::stoi(md.at("cameras"));
  c.seed = std::stoi(md.at("seed"));
  const int n_text = std::stoi(md.at("n_text"));
  c.tokens = t->at("tokens").data;
  for (float v : t->at("is_image").data)
    c.is_image.push_back(v != 0.0f ? 1 : 0);
  for (float v : t->at("valid").data)
    c.valid.push_back(v != 0.0f ? 1 : 0);
  for (int i = 0; i < n_text; ++i)
    c.text_ids.push_back(
        static_cast<std::int32_t>(t->at("text_ids").data[static_cast<std::size_t>(i)]));
  return c;
}

Result<RawTensors> readAllTensors(const std::string& path,
                                  std::map<std::string, std::string>* metadata) {
  auto f = SafetensorsFile::open(path);
  if (!f) return makeError(f.error());
  RawTensors out;
  for (const auto& [name, info] : f->tensors()) {
    auto v = f->readAllF32(info);
    if (!v) return makeError(v.error());
    out[name] = RawTensor{info.shape, std::move(*v)};
  }
  if (metadata) *metadata = f->metadata();
  return out;
}

namespace {
std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
      o += buf;
    } else {
      o += c;
    }
  }
  return o + "\"";
}
}  // namespace

void writeSafetensors(const std::string& path, const RawTensors& tensors,
                      const std::map<std::string, std::string>& metadata) {
  std::string header = "{";
  std::size_t offset = 0;
  bool first = true;
  for (const auto& [name, t] : tensors) {
    std::string shape;
    for (std::size_t d : t.shape)
      shape += (shape.empty() ? "" : ",") + std::to_string(d);
    const std::size_t bytes = t.data.size() * 4;
    header += std::string(first ? "" : ",") + jsonString(name) + ":{\"dtype\":\"F32\",\"shape\":[" +
              shape + "],\"data_offsets\":[" + std::to_string(offset) + "," +
              std::to_string(offset + bytes) + "]}";
    offset += bytes;
    first = false;
  }
  if (!metadata.empty()) {
    header += std::string(first ? "" : ",") + "\"__metadata__\":{";
    bool f2 = true;
    for (const auto& [k, v] : metadata) {
      header += std::string(f2 ? "" : ",") + jsonString(k) + ":" + jsonString(v);
      f2 = false;
    }
    header += "}";
  }
  header += "}";
  while (header.size() % 8 != 0)
    header += ' ';
  std::ofstream o(path, std::ios::binary);
  const std::uint64_t n = header.size();
  o.write(reinterpret_cast<const char*>(&n), 8);
  o.write(header.data(), static_cast<std::streamsize>(header.size()));
  for (const auto& [name, t] : tensors) {
    (void)name;
    o.write(reinterpret_cast<const char*>(t.data.data()),
            static_cast<std::streamsize>(t.data.size() * 4));
  }
}

}  // namespace drift::vision::test
