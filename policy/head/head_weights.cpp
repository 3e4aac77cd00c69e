#include "policy/head/head_weights.hpp"

#include <algorithm>

namespace drift::policy {

namespace {

class Loader {
 public:
  Loader(const SafetensorsFile& f, int embodiment)
      : f_(f), e_(static_cast<std::size_t>(embodiment)) {}

  // nn.Linear: weight [out, in] row-major, bias [out].
  Result<void> linear(const std::string& name, LinearWeights& l) {
    const TensorInfo& w = *f_.find(name + ".weight");
    const TensorInfo& b = *f_.find(name + ".bias");
    auto wd = f_.readAllF32(w);
    if (!wd) return makeError(wd.error());
    const auto out = static_cast<Eigen::Index>(w.shape[0]);
    const auto in = static_cast<Eigen::Index>(w.shape[1]);
    l.w = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        wd->data(), out, in);
    return vec(b, 0, l.b);
  }

  // Embodiment-specific: w [E, in, out], b [E, out]. Slice e of w, row-major [in, out], has
  // exactly the bytes of a column-major [out, in] matrix, so it is read in place.
  Result<void> embodiment(const std::string& name, LinearWeights& l) {
    const TensorInfo& w = *f_.find(name + ".w");
    const TensorInfo& b = *f_.find(name + ".b");
    const std::size_t in = w.shape[1], out = w.shape[2];
    l.w.resize(static_cast<Eigen::Index>(out), static_cast<Eigen::Index>(in));
    auto r = f_.readF32(w, e_ * in * out, in * out, l.w.data());
    if (!r) return r;
    return vec(b, e_ * out, l.b);
  }

  Result<void> norm(const std::string& name, NormWeights& n) {
    auto r = vec(*f_.find(name + ".weight"), 0, n.gamma);
    if (!r) return r;
    return vec(*f_.find(name + ".bias"), 0, n.beta);
  }

  // nn.Embedding [H, d] row-major == column-major [d, H].
  Result<void> table(const std::string& name, Mat& m) {
    const TensorInfo& t = *f_.find(name);
    m.resize(static_cast<Eigen::Index>(t.shape[1]), static_cast<Eigen::Index>(t.shape[0]));
    return f_.readF32(t, 0, t.numel, m.data());
  }

 private:
  Result<void> vec(const TensorInfo& t, std::size_t first, Vec& v) {
    const std::size_t n = t.shape.back();
    v.resize(static_cast<Eigen::Index>(n));
    return f_.readF32(t, first, n, v.data());
  }

  const SafetensorsFile& f_;
  std::size_t e_;
};

}  // namespace

Result<HeadWeights> loadHeadWeights(const SafetensorsFile& file, const HeadConfig& cfg,
                                    int embodiment) {
  const std::string& path = file.path();
  if (embodiment < 0 || embodiment >= cfg.n_embodiments) {
    return makeError(path + ": embodiment id " + std::to_string(embodiment) +
                     " is outside the file's " + std::to_string(cfg.n_embodiments) +
                     " embodiments");
  }
  auto checked = checkHeadTensors(file, cfg);
  if (!checked) return makeError(checked.error());

  Loader ld(file, embodiment);
  HeadWeights w;
  std::vector<Result<void>> rs;
  auto check = [&](Result<void> r) -> bool {
    if (!r) rs.push_back(std::move(r));
    return rs.empty();
  };
  check(ld.norm("vl_norm", w.vl_norm)) && check(ld.linear("vl_proj", w.vl_proj)) &&
      check(ld.embodiment("state_enc.l1", w.state1)) &&
      check(ld.embodiment("state_enc.l2", w.state2)) &&
      check(ld.embodiment("action_enc.l1", w.action1)) &&
      check(ld.embodiment("action_enc.l2", w.action2)) &&
      check(ld.embodiment("action_enc.l3", w.action3)) &&
      check(ld.table("pos_emb.weight", w.pos_emb)) && check(ld.norm("final_norm", w.final_norm)) &&
      check(ld.embodiment("decoder.l1", w.dec1)) && check(ld.embodiment("decoder.l2", w.dec2));
  if (rs.empty() && cfg.prefix_conditioning) {
    check(ld.linear("prefix_enc.fc1", w.prefix1)) &&
        check(ld.linear("prefix_enc.fc2", w.prefix2)) &&
        check(ld.linear("prefix_mask_emb", w.prefix_mask)) &&
        check(ld.table("overlap_emb.weight", w.overlap_emb)) &&
        check(ld.table("offset_emb.weight", w.offset_emb));
  }
  w.blocks.resize(static_cast<std::size_t>(cfg.n_blocks));
  for (int b = 0; b < cfg.n_blocks && rs.empty(); ++b) {
    const std::string p = "blocks." + std::to_string(b) + ".";
    BlockWeights& bw = w.blocks[static_cast<std::size_t>(b)];
    LinearWeights qkv;
    check(ld.norm(p + "norm1", bw.norm1)) && check(ld.linear(p + "self_attn.qkv", qkv)) &&
        check(ld.linear(p + "self_attn.out", bw.self_out)) &&
        check(ld.norm(p + "norm2", bw.norm2)) && check(ld.linear(p + "cross_attn.q", bw.cross_q)) &&
        check(ld.linear(p + "cross_attn.kv", bw.cross_kv)) &&
        check(ld.linear(p + "cross_attn.out", bw.cross_out)) &&
        check(ld.norm(p + "norm3", bw.norm3)) && check(ld.linear(p + "ffn.fc1", bw.ffn1)) &&
        check(ld.linear(p + "ffn.fc2", bw.ffn2));
    if (!rs.empty()) break;
    const Eigen::Index d = cfg.d_model;
    LinearWeights* parts[] = {&bw.self_q, &bw.self_k, &bw.self_v};
    for (Eigen::Index j = 0; j < 3; ++j) {
      parts[j]->w = qkv.w.middleRows(j * d, d);
      parts[j]->b = qkv.b.segment(j * d, d);
    }
  }
  if (!rs.empty()) return makeError(rs.front().error());
  return w;
}

Eigen::Index packHeadWeights(HeadWeights& w, Eigen::Index request_cols, Eigen::Index memory_cols,
                             WeightType type) {
  Eigen::Index scratch = 0;
  const auto pack = [&](LinearWeights& l, Eigen::Index cols) {
    if (l.w.size() == 0) return;  // absent module (unconditioned head)
    scratch = std::max(scratch, packedScratchSize(l.in(), cols));
    l.pack(type);
  };
  for (LinearWeights* l :
       {&w.state1, &w.state2, &w.prefix1, &w.prefix2, &w.prefix_mask, &w.dec1, &w.dec2}) {
    pack(*l, request_cols);
  }
  // The memory-token layers (once per feature frame, up to max_vl_tokens columns).
  pack(w.vl_proj, memory_cols);
  for (BlockWeights& b : w.blocks) {
    for (LinearWeights* l : {&b.self_q, &b.self_k, &b.self_v, &b.self_out, &b.cross_q, &b.cross_out,
                             &b.ffn1, &b.ffn2}) {
      pack(*l, request_cols);
    }
    pack(b.cross_kv, memory_cols);
  }
  return scratch;
}

}  // namespace drift::policy

namespace drift::policy {

std::size_t headWeightBytes(const HeadWeights& w) {
  std::size_t bytes = 0;
  const auto add = [&](const LinearWeights& l) {
    bytes +=
        l.packed.rows > 0 ? l.packed.bytes() : static_cast<std::size_t>(l.w.size()) * sizeof(float);
    bytes += static_cast<std::size_t>(l.b.size()) * sizeof(float);
  };
  for (const LinearWeights* l :
       {&w.vl_proj, &w.state1, &w.state2, &w.action1, &w.action2, &w.action3, &w.prefix1,
        &w.prefix2, &w.prefix_mask, &w.dec1, &w.dec2}) {
    add(*l);
  }
  for (const BlockWeights& b : w.blocks) {
    for (const LinearWeights* l : {&b.self_q, &b.self_k, &b.self_v, &b.self_out, &b.cross_q,
                                   &b.cross_kv, &b.cross_out, &b.ffn1, &b.ffn2}) {
      add(*l);
    }
  }
  return bytes;
}

}  // namespace drift::policy
