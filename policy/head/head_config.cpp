#include "policy/head/head_config.hpp"

#include <charconv>
#include <cmath>

#include "policy/head/safetensors.hpp"

namespace drift::policy {

namespace {

// Generous bounds: they only exist so that a corrupt file cannot make us allocate terabytes.
constexpr long kMaxDim = 1 << 16;

Result<int> intField(const std::map<std::string, std::string>& md, const std::string& key,
                     const std::string& what, long lo, long hi) {
  auto it = md.find(key);
  if (it == md.end()) return makeError(what + ": __metadata__ lacks \"" + key + "\"");
  long v = 0;
  const std::string& s = it->second;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || v < lo || v > hi) {
    return makeError(what + ": __metadata__ \"" + key + "\" = \"" + s +
                     "\" is not an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "]");
  }
  return static_cast<int>(v);
}

}  // namespace

Result<HeadConfig> parseHeadConfig(const std::map<std::string, std::string>& md,
                                   const std::string& what) {
  auto fmt = md.find("format");
  if (fmt == md.end() || fmt->second != kHeadFormat) {
    return makeError(what + ": __metadata__ \"format\" must be \"" + kHeadFormat +
                     "\" (not a DrifOv head export)");
  }
  HeadConfig c;
  struct Field {
    const char* key;
    int* dst;
    long lo;
  };
  const Field fields[] = {
      {"n_blocks", &c.n_blocks, 1},
      {"d_model", &c.d_model, 2},
      {"n_heads", &c.n_heads, 1},
      {"ffn_dim", &c.ffn_dim, 1},
      {"horizon", &c.horizon, 1},
      {"max_state_dim", &c.max_state_dim, 1},
      {"max_action_dim", &c.max_action_dim, 1},
      {"vl_dim", &c.vl_dim, 1},
      {"n_embodiments", &c.n_embodiments, 1},
      {"state_hidden", &c.state_hidden, 1},
      {"decoder_hidden", &c.decoder_hidden, 1},
  };
  for (const Field& f : fields) {
    auto v = intField(md, f.key, what, f.lo, kMaxDim);
    if (!v) return makeError(v.error());
    *f.dst = *v;
  }
  auto pc = intField(md, "prefix_conditioning", what, 0, 1);
  if (!pc) return makeError(pc.error());
  c.prefix_conditioning = *pc == 1;
  if (md.count("max_offset_steps") != 0) {
    auto mo = intField(md, "max_offset_steps", what, 0, c.horizon - 1);
    if (!mo) return makeError(mo.error());
    c.max_offset_steps = *mo;
  }
  auto eps = md.find("ln_eps");
  if (eps == md.end()) return makeError(what + ": __metadata__ lacks \"ln_eps\"");
  {
    double e = 0.0;
    const std::string& s = eps->second;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), e);
    if (ec != std::errc() || p != s.data() + s.size() || !(e > 0.0) || e > 1.0) {
      return makeError(what + ": __metadata__ \"ln_eps\" = \"" + s +
                       "\" is not a number in (0, 1]");
    }
    c.ln_eps = static_cast<float>(e);
  }
  if (c.d_model % c.n_heads != 0) {
    return makeError(what + ": d_model " + std::to_string(c.d_model) +
                     " is not divisible by n_heads " + std::to_string(c.n_heads));
  }
  if (c.d_model % 2 != 0) {
    return makeError(what + ": d_model must be even (sinusoidal time encoding)");
  }
  return c;
}

std::map<std::string, std::vector<std::size_t>> expectedTensors(const HeadConfig& c) {
  using S = std::vector<std::size_t>;
  const auto z = [](int v) { return static_cast<std::size_t>(v); };
  const std::size_t d = z(c.d_model), E = z(c.n_embodiments), H = z(c.horizon);
  const std::size_t A = z(c.max_action_dim), Sd = z(c.max_state_dim);
  std::map<std::string, S> t;
  const auto linear = [&](const std::string& n, std::size_t in, std::size_t out) {
    t[n + ".weight"] = S{out, in};  // torch.nn.Linear layout
    t[n + ".bias"] = S{out};
  };
  const auto emb_linear = [&](const std::string& n, std::size_t in, std::size_t out) {
    t[n + ".w"] = S{E, in, out};  // embodiment-specific: W[E, in, out], b[E, out]
    t[n + ".b"] = S{E, out};
  };
  const auto norm = [&](const std::string& n, std::size_t dim) {
    t[n + ".weight"] = S{dim};
    t[n + ".bias"] = S{dim};
  };
  norm("vl_norm", z(c.vl_dim));
  linear("vl_proj", z(c.vl_dim), d);
  emb_linear("state_enc.l1", Sd, z(c.state_hidden));
  emb_linear("state_enc.l2", z(c.state_hidden), d);
  emb_linear("action_enc.l1", A, d);
  emb_linear("action_enc.l2", 2 * d, d);
  emb_linear("action_enc.l3", d, d);
  if (c.prefix_conditioning) {
    linear("prefix_enc.fc1", A, d);
    linear("prefix_enc.fc2", d, d);
    linear("prefix_mask_emb", A, d);
    t["overlap_emb.weight"] = S{H, d};
    t["offset_emb.weight"] = S{H, d};
  }
  t["pos_emb.weight"] = S{H, d};
  for (int b = 0; b < c.n_blocks; ++b) {
    const std::string p = "blocks." + std::to_string(b) + ".";
    norm(p + "norm1", d);
    linear(p + "self_attn.qkv", d, 3 * d);
    linear(p + "self_attn.out", d, d);
    norm(p + "norm2", d);
    linear(p + "cross_attn.q", d, d);
    linear(p + "cross_attn.kv", d, 2 * d);
    linear(p + "cross_attn.out", d, d);
    norm(p + "norm3", d);
    linear(p + "ffn.fc1", d, z(c.ffn_dim));
    linear(p + "ffn.fc2", z(c.ffn_dim), d);
  }
  norm("final_norm", d);
  emb_linear("decoder.l1", d, z(c.decoder_hidden));
  emb_linear("decoder.l2", z(c.decoder_hidden), A);
  return t;
}

Result<void> checkHeadTensors(const SafetensorsFile& file, const HeadConfig& cfg) {
  return checkTensorSet(file, expectedTensors(cfg),
                        std::string("a ") + kHeadFormat + " head with prefix_conditioning=" +
                            (cfg.prefix_conditioning ? "1" : "0"));
}

}  // namespace drift::policy
