// Load, validation and the public API of the head; the forward pass is in head_forward.cpp.
#include "policy/head/drifov_head.hpp"

#include <malloc.h>

#include <cmath>

#include "policy/head/head_impl.hpp"
#include "policy/head/safetensors.hpp"

namespace drift::policy {

const char* headStatusMessage(HeadStatus s) noexcept {
  switch (s) {
    case HeadStatus::kOk:
      return "ok";
    case HeadStatus::kBadTokenShape:
      return "vl_tokens is not [S, vl_dim] or is_image/token_valid do not have S entries";
    case HeadStatus::kTooManyTokens:
      return "more backbone tokens than max_vl_tokens (the buffers sized at load)";
    case HeadStatus::kBadStateShape:
      return "state does not have state_dim entries";
    case HeadStatus::kBadPrefixLength:
      return "prefix length L outside [0, H - 1]";
    case HeadStatus::kOffsetExceedsPrefix:
      return "request rejected: execution offset exceeds the committed prefix length L "
             "(the chunk would start after its prefix expired)";
    case HeadStatus::kNegativeOffset:
      return "execution offset is negative";
    case HeadStatus::kBadPrefixShape:
      return "prefix is not [L, action_dim] or prefix_mask is neither empty nor [L, action_dim]";
    case HeadStatus::kBadOutputShape:
      return "output span does not hold H * action_dim floats";
    case HeadStatus::kNonFiniteInput:
      return "state or committed prefix contains NaN or infinity";
    case HeadStatus::kNonFiniteTokens:
      return "a VL token contains NaN or infinity";
  }
  return "unknown head status";
}

DrifOvHead::DrifOvHead(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DrifOvHead::DrifOvHead(DrifOvHead&&) noexcept = default;
DrifOvHead& DrifOvHead::operator=(DrifOvHead&&) noexcept = default;
DrifOvHead::~DrifOvHead() = default;

const HeadDims& DrifOvHead::dims() const noexcept {
  return impl_->dims;
}

DrifOvHead::CacheStats DrifOvHead::cacheStats() const noexcept {
  return {impl_->cache_hits, impl_->cache_misses};
}

void DrifOvHead::invalidateFeatureCache() noexcept {
  impl_->cache_valid = false;
}

Result<DrifOvHead> DrifOvHead::load(const HeadLoadOptions& o) {
  if (o.max_vl_tokens < 1 || o.max_vl_tokens > 65536) {
    return makeError("head max_vl_tokens must be in [1, 65536], got " +
                     std::to_string(o.max_vl_tokens));
  }
  auto file = SafetensorsFile::open(o.weights_path);
  if (!file) return makeError(file.error());
  auto cfg = parseHeadConfig(file->metadata(), o.weights_path);
  if (!cfg) return makeError(cfg.error());
  auto stats = NormalizationStats::load(o.stats_path);
  if (!stats) return makeError(stats.error());
  if (stats->state.dim() > static_cast<std::size_t>(cfg->max_state_dim)) {
    return makeError(o.stats_path + ": state has " + std::to_string(stats->state.dim()) +
                     " dims, more than the model's max_state_dim " +
                     std::to_string(cfg->max_state_dim));
  }
  if (stats->action.dim() > static_cast<std::size_t>(cfg->max_action_dim)) {
    return makeError(o.stats_path + ": action has " + std::to_string(stats->action.dim()) +
                     " dims, more than the model's max_action_dim " +
                     std::to_string(cfg->max_action_dim));
  }
  auto weights = loadHeadWeights(*file, *cfg, o.embodiment_id);
  if (!weights) return makeError(weights.error());
  auto pool = ThreadPool::create(o.threads, o.cpus);
  if (!pool) return makeError(pool.error());

  auto impl = std::make_unique<Impl>();
  impl->cfg = *cfg;
  impl->w = std::move(weights.value());
  impl->stats = std::move(stats.value());
  impl->pool = std::move(pool.value());
  HeadDims& d = impl->dims;
  d.n_blocks = cfg->n_blocks;
  d.d_model = cfg->d_model;
  d.n_heads = cfg->n_heads;
  d.ffn_dim = cfg->ffn_dim;
  d.horizon = cfg->horizon;
  d.vl_dim = cfg->vl_dim;
  d.max_state_dim = cfg->max_state_dim;
  d.max_action_dim = cfg->max_action_dim;
  d.state_dim = static_cast<int>(impl->stats.state.dim());
  d.action_dim = static_cast<int>(impl->stats.action.dim());
  d.max_vl_tokens = o.max_vl_tokens;
  d.prefix_conditioning = cfg->prefix_conditioning;
  d.max_offset_steps = cfg->max_offset_steps;
  d.dtype = o.dtype;
  impl->prepare(o.max_vl_tokens);
  // The weights were read as FP32 matrices and freed one by one as they were packed; glibc
  // keeps such freed blocks in its heap (its mmap threshold grows after the first large
  // free), which left the resident size at 1.2x (f32) and 2.1x (bf16) of the packed weights.
  // Hand them back now; setup only.
  malloc_trim(0);
  return DrifOvHead(std::move(impl));
}

namespace {

bool allFinite(std::span<const float> v) noexcept {
  for (float x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

HeadStatus validate(const HeadDims& d, const HeadRequest& r, std::size_t out_size) noexcept {
  const auto vl_dim = static_cast<std::size_t>(d.vl_dim);
  if (r.vl_tokens.size() % vl_dim != 0) return HeadStatus::kBadTokenShape;
  const std::size_t s = r.vl_tokens.size() / vl_dim;
  if (r.is_image.size() != s || r.token_valid.size() != s) return HeadStatus::kBadTokenShape;
  if (s > static_cast<std::size_t>(d.max_vl_tokens)) return HeadStatus::kTooManyTokens;
  if (r.state.size() != static_cast<std::size_t>(d.state_dim)) return HeadStatus::kBadStateShape;
  if (r.prefix_len < 0 || r.prefix_len > d.horizon - 1) return HeadStatus::kBadPrefixLength;
  if (r.offset < 0) return HeadStatus::kNegativeOffset;
  if (r.offset > r.prefix_len) return HeadStatus::kOffsetExceedsPrefix;
  const auto prefix_size =
      static_cast<std::size_t>(r.prefix_len) * static_cast<std::size_t>(d.action_dim);
  if (r.prefix.size() != prefix_size) return HeadStatus::kBadPrefixShape;
  if (!r.prefix_mask.empty() && r.prefix_mask.size() != prefix_size) {
    return HeadStatus::kBadPrefixShape;
  }
  if (out_size != static_cast<std::size_t>(d.horizon) * static_cast<std::size_t>(d.action_dim)) {
    return HeadStatus::kBadOutputShape;
  }
  if (!allFinite(r.state)) return HeadStatus::kNonFiniteInput;
  // Padding tokens too: a NaN key survives an additive attention mask (NaN + -inf = NaN).
  if (!allFinite(r.vl_tokens)) return HeadStatus::kNonFiniteTokens;
  for (std::size_t i = 0; i < r.prefix.size(); ++i) {
    const bool committed = r.prefix_mask.empty() || r.prefix_mask[i] != 0;
    if (committed && !std::isfinite(r.prefix[i])) return HeadStatus::kNonFiniteInput;
  }
  return HeadStatus::kOk;
}

}  // namespace

HeadStatus DrifOvHead::predict(const HeadRequest& r, std::span<float> out) noexcept {
  // allocation-free: validation, then Impl::forward on preallocated buffers.
  const HeadStatus s = validate(impl_->dims, r, out.size());
  if (s != HeadStatus::kOk) return s;
  impl_->forward(r, out);
  return HeadStatus::kOk;
}

}  // namespace drift::policy
