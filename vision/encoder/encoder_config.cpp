#include "vision/encoder/encoder_config.hpp"

#include <cmath>
#include <set>

#include "policy/head/safetensors.hpp"
#include "policy/head/strict_json.hpp"

namespace drift::vision {

namespace {

// The head's strict JSON reader (policy/head/strict_json.hpp).
using policy::checkTensorSet;
using policy::findMember;
using policy::Json;
using policy::kindName;
using policy::parseStrictJson;

// Generous bounds: they only exist so that a corrupt file cannot make us allocate terabytes.
constexpr double kMaxDim = 1 << 16;

class Fields {
 public:
  Fields(const Json& obj, std::string what) : obj_(obj), what_(std::move(what)) {}

  enum class Kind { kNumber, kArray };

  Result<const Json*> get(const std::string& key, Kind kind) {
    seen_.insert(key);
    const Json* v = findMember(obj_, key);
    if (!v) return makeError(what_ + ": config lacks \"" + key + "\"");
    if (kind == Kind::kNumber ? !v->is_number() : !v->is_array()) {
      return makeError(what_ + ": config \"" + key + "\" must be a " +
                       (kind == Kind::kNumber ? "number" : "array") + ", not a " + kindName(*v));
    }
    return v;
  }

  Result<void> integer(const std::string& key, int& dst, double lo, double hi = kMaxDim) {
    auto v = get(key, Fields::Kind::kNumber);
    if (!v) return makeError(v.error());
    const double x = (*v)->get<double>();
    if (!(x >= lo && x <= hi) || std::floor(x) != x) {
      return makeError(what_ + ": config \"" + key + "\" must be an integer in [" +
                       std::to_string(static_cast<long>(lo)) + ", " +
                       std::to_string(static_cast<long>(hi)) + "]");
    }
    dst = static_cast<int>(x);
    return {};
  }

  Result<void> triple(const std::string& key, std::array<float, 3>& dst, bool positive) {
    auto v = get(key, Fields::Kind::kArray);
    if (!v) return makeError(v.error());
    const Json& a = **v;
    bool ok = a.size() == 3;
    for (std::size_t i = 0; ok && i < 3; ++i) {
      ok = a[i].is_number() && std::isfinite(a[i].get<double>()) &&
           (!positive || a[i].get<double>() > 0);
      if (ok) dst[i] = static_cast<float>(a[i].get<double>());
    }
    if (!ok) {
      return makeError(what_ + ": config \"" + key + "\" must be 3 finite numbers" +
                       (positive ? " > 0" : ""));
    }
    return {};
  }

  // Keys not read by anyone are errors: a newer or misspelled config must not load silently.
  Result<void> noOthers() const {
    for (const auto& [k, v] : obj_.items()) {
      (void)v;
      if (!seen_.count(k)) return makeError(what_ + ": config has unknown key \"" + k + "\"");
    }
    return {};
  }

 private:
  const Json& obj_;
  std::string what_;
  std::set<std::string> seen_;
};

}  // namespace

int encoderPoolSide(const EncoderDims& d) {
  int k = 0;
  while ((k + 1) * (k + 1) <= d.image_tokens)
    ++k;
  return k;
}

Result<EncoderDims> parseEncoderConfig(const std::map<std::string, std::string>& md,
                                       const std::string& what) {
  auto fmt = md.find("format");
  if (fmt == md.end() || fmt->second != kEncoderFormat) {
    return makeError(what + ": __metadata__ \"format\" must be \"" + kEncoderFormat +
                     "\" (not a built-in vision encoder export)");
  }
  auto cfg_it = md.find("config");
  if (cfg_it == md.end()) return makeError(what + ": __metadata__ lacks \"config\"");
  auto json = parseStrictJson(cfg_it->second, what + " __metadata__ config");
  if (!json) return makeError(json.error());
  if (!json->is_object()) return makeError(what + ": __metadata__ config is not a JSON object");

  EncoderDims d;
  Fields f(*json, what);
  struct Int {
    const char* key;
    int* dst;
    double lo;
  };
  const Int ints[] = {
      {"image_size", &d.image_size, 1},
      {"patch", &d.patch, 1},
      {"d_model", &d.d_model, 1},
      {"n_blocks", &d.n_blocks, 0},
      {"n_heads", &d.n_heads, 1},
      {"ffn_dim", &d.ffn_dim, 1},
      {"image_tokens", &d.image_tokens, 1},
      {"vl_dim", &d.vl_dim, 1},
      {"max_text_tokens", &d.max_text_tokens, 0},
      {"max_cameras", &d.max_cameras, 1},
  };
  for (const Int& i : ints) {
    auto r =
        f.integer(i.key, *i.dst, i.lo, i.key == std::string("max_text_tokens") ? 4096 : kMaxDim);
    if (!r) return makeError(r.error());
  }
  {
    auto eps = f.get("ln_eps", Fields::Kind::kNumber);
    if (!eps) return makeError(eps.error());
    const double e = (*eps)->get<double>();
    if (!(e > 0.0 && e <= 1.0)) return makeError(what + ": config \"ln_eps\" must be in (0, 1]");
    d.ln_eps = static_cast<float>(e);
  }
  for (auto r : {f.triple("mean", d.mean, false), f.triple("std", d.std, true)}) {
    if (!r) return makeError(r.error());
  }
  {
    auto vocab = f.get("vocab", Fields::Kind::kArray);
    if (!vocab) return makeError(vocab.error());
    for (const Json& w : **vocab) {
      if (!w.is_string()) return makeError(what + ": config \"vocab\" must hold strings only");
      d.vocab.push_back(w.get_ref<const std::string&>());
    }
  }
  if (auto r = f.noOthers(); !r) return makeError(r.error());

  if (d.image_size % d.patch != 0) {
    return makeError(what + ": image_size " + std::to_string(d.image_size) +
                     " is not a multiple of patch " + std::to_string(d.patch));
  }
  if (d.d_model % d.n_heads != 0) {
    return makeError(what + ": d_model " + std::to_string(d.d_model) +
                     " is not divisible by n_heads " + std::to_string(d.n_heads));
  }
  const int k = encoderPoolSide(d);
  if (k * k != d.image_tokens || k > encoderGrid(d)) {
    return makeError(
        what + ": image_tokens " + std::to_string(d.image_tokens) +
        " is not k*k with k <= image_size / patch = " + std::to_string(encoderGrid(d)));
  }
  if (static_cast<double>(encoderGrid(d)) * encoderGrid(d) > kMaxDim) {
    return makeError(what + ": more than 65536 patches per image");
  }
  return d;
}

std::map<std::string, std::vector<std::size_t>> expectedEncoderTensors(const EncoderDims& e) {
  using S = std::vector<std::size_t>;
  const auto z = [](int v) { return static_cast<std::size_t>(v); };
  const std::size_t d = z(e.d_model), p = z(e.patch), g = z(encoderGrid(e));
  std::map<std::string, S> t;
  const auto linear = [&](const std::string& n, std::size_t in, std::size_t out) {
    t[n + ".weight"] = S{out, in};  // torch.nn.Linear layout
    t[n + ".bias"] = S{out};
  };
  const auto norm = [&](const std::string& n) {
    t[n + ".weight"] = S{d};
    t[n + ".bias"] = S{d};
  };
  linear("patch_embed", 3 * p * p, d);
  t["pos_emb.weight"] = S{g * g, d};
  t["cam_emb.weight"] = S{z(e.max_cameras), d};
  for (int b = 0; b < e.n_blocks; ++b) {
    const std::string pre = "blocks." + std::to_string(b) + ".";
    norm(pre + "norm1");
    linear(pre + "attn.qkv", d, 3 * d);
    linear(pre + "attn.out", d, d);
    norm(pre + "norm2");
    linear(pre + "mlp.fc1", d, z(e.ffn_dim));
    linear(pre + "mlp.fc2", z(e.ffn_dim), d);
  }
  norm("final_norm");
  linear("proj", d, z(e.vl_dim));
  t["text_emb.weight"] = S{e.vocab.size(), z(e.vl_dim)};
  t["text_pos.weight"] = S{z(e.max_text_tokens), z(e.vl_dim)};
  return t;
}

Result<void> checkEncoderTensors(const SafetensorsFile& file, const EncoderDims& e) {
  return checkTensorSet(file, expectedEncoderTensors(e),
                        std::string("a ") + kEncoderFormat + " encoder with this config");
}

}  // namespace drift::vision
