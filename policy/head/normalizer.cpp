#include "policy/head/normalizer.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "policy/head/strict_json.hpp"

namespace drift::policy {

namespace {
constexpr float kEps = 1e-6f;

bool degenerate(NormMode m, float lo, float hi) {
  if (m == NormMode::kMinMax || m == NormMode::kPercentile) return !(hi - lo > kEps);
  if (m == NormMode::kMeanStd) return !(hi > kEps);
  return false;
}
}  // namespace

struct NormalizerBuilder {
  static Result<Normalizer> build(const Json& groups, const std::string& where) {
    if (!groups.is_array()) return makeError(where + " must be an array of groups");
    Normalizer n;
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
      const Json& g = groups[gi];
      std::string gw = where + "[" + std::to_string(gi) + "]";
      if (!g.is_object()) return makeError(gw + " is not an object");
      if (const Json* name = findMember(g, "name"); name && name->is_string()) {
        gw += " (\"" + name->get_ref<const std::string&>() + "\")";
      }
      const Json* mode = findMember(g, "mode");
      if (!mode || !mode->is_string()) return makeError(gw + ": missing string \"mode\"");
      NormMode m{};
      const char* lo_key = "min";
      const char* hi_key = "max";
      if (mode->get_ref<const std::string&>() == "min_max") {
        m = NormMode::kMinMax;
      } else if (mode->get_ref<const std::string&>() == "percentile") {
        m = NormMode::kPercentile;
        lo_key = "q01";
        hi_key = "q99";
      } else if (mode->get_ref<const std::string&>() == "mean_std") {
        m = NormMode::kMeanStd;
        lo_key = "mean";
        hi_key = "std";
      } else if (mode->get_ref<const std::string&>() == "identity") {
        m = NormMode::kIdentity;
      } else {
        return makeError(gw + ": unknown mode \"" + mode->get_ref<const std::string&>() +
                         "\" (min_max, percentile, mean_std, identity)");
      }
      // The group's dim is the length of the first array present; all must agree.
      std::size_t dim = 0;
      bool have_dim = false;
      for (const char* key : {"min", "max", "mean", "std", "q01", "q99"}) {
        const Json* a = findMember(g, key);
        if (!a) continue;
        if (!a->is_array()) return makeError(gw + ": \"" + key + "\" is not an array");
        for (const auto& x : *a) {
          if (!x.is_number() || !std::isfinite(x.get<double>())) {
            return makeError(gw + ": \"" + key + "\" holds a non-finite or non-number value");
          }
        }
        if (!have_dim) {
          dim = a->size();
          have_dim = true;
        } else if (a->size() != dim) {
          return makeError(gw + ": \"" + key + "\" has " + std::to_string(a->size()) +
                           " entries, expected " + std::to_string(dim));
        }
      }
      if (!have_dim || dim == 0) return makeError(gw + ": no statistics arrays");
      const Json* lo = findMember(g, lo_key);
      const Json* hi = findMember(g, hi_key);
      if (m != NormMode::kIdentity && (!lo || !hi)) {
        return makeError(gw + ": mode \"" + mode->get_ref<const std::string&>() + "\" needs \"" +
                         lo_key + "\" and \"" + hi_key + "\"");
      }
      float clip = std::numeric_limits<float>::infinity();
      if (const Json* c = findMember(g, "clip")) {
        if (!c->is_number() || !(c->get<double>() > 0.0)) {
          return makeError(gw + ": \"clip\" must be a positive number");
        }
        clip = static_cast<float>(c->get<double>());
      }
      for (std::size_t j = 0; j < dim; ++j) {
        n.mode_.push_back(m);
        n.lo_.push_back(lo && m != NormMode::kIdentity ? static_cast<float>((*lo)[j].get<double>())
                                                       : 0.0f);
        n.hi_.push_back(hi && m != NormMode::kIdentity ? static_cast<float>((*hi)[j].get<double>())
                                                       : 1.0f);
        n.clip_.push_back(clip);
      }
    }
    return n;
  }
};

float Normalizer::normalizeOne(std::size_t j, float x) const noexcept {
  const NormMode m = mode_[j];
  const float lo = lo_[j], hi = hi_[j];
  float y = x;
  if (degenerate(m, lo, hi)) {
    y = 0.0f;
  } else if (m == NormMode::kMinMax || m == NormMode::kPercentile) {
    y = 2.0f * (x - lo) / (hi - lo) - 1.0f;
  } else if (m == NormMode::kMeanStd) {
    y = (x - lo) / hi;
  }
  return std::clamp(y, -clip_[j], clip_[j]);
}

float Normalizer::unnormalizeOne(std::size_t j, float y) const noexcept {
  const NormMode m = mode_[j];
  const float lo = lo_[j], hi = hi_[j];
  const float v = std::clamp(y, -clip_[j], clip_[j]);
  if (degenerate(m, lo, hi)) return lo;
  if (m == NormMode::kMinMax || m == NormMode::kPercentile)
    return (v + 1.0f) * 0.5f * (hi - lo) + lo;
  if (m == NormMode::kMeanStd) return v * hi + lo;
  return v;
}

void Normalizer::normalizePadded(std::span<const float> in, std::span<float> out) const noexcept {
  const std::size_t n = std::min({dim(), in.size(), out.size()});
  for (std::size_t j = 0; j < n; ++j)
    out[j] = normalizeOne(j, in[j]);
  for (std::size_t j = n; j < out.size(); ++j)
    out[j] = 0.0f;
}

void Normalizer::unnormalize(std::span<const float> in, std::span<float> out) const noexcept {
  const std::size_t n = std::min({dim(), in.size(), out.size()});
  for (std::size_t j = 0; j < n; ++j)
    out[j] = unnormalizeOne(j, in[j]);
}

Result<NormalizationStats> NormalizationStats::fromJson(const std::string& text,
                                                        const std::string& what) {
  auto doc = parseStrictJson(text, what);
  if (!doc) return makeError(doc.error());
  if (!doc->is_object()) return makeError(what + ": top level is not an object");
  NormalizationStats s;
  for (const char* key : {"state", "action"}) {
    const Json* g = findMember(*doc, key);
    if (!g) return makeError(what + ": missing \"" + key + "\"");
    auto n = NormalizerBuilder::build(*g, what + ": \"" + key + "\"");
    if (!n) return makeError(n.error());
    (std::string(key) == "state" ? s.state : s.action) = std::move(n.value());
  }
  return s;
}

Result<NormalizationStats> NormalizationStats::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return errnoError("cannot open normalizer stats " + path);
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return errnoError("cannot read normalizer stats " + path);
  return fromJson(ss.str(), path);
}

}  // namespace drift::policy
