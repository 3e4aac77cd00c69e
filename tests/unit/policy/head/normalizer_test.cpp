// Normalizer modes, degenerate ranges, clipping, padding/slicing and stats-file errors.
#include <gtest/gtest.h>

#include <vector>

#include "policy/head/normalizer.hpp"

namespace drift::policy {
namespace {

NormalizationStats mustParse(const std::string& json) {
  auto s = NormalizationStats::fromJson(json, "stats.json");
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error());
  return s.ok() ? std::move(s.value()) : NormalizationStats{};
}

std::string wrap(const std::string& state_groups) {
  return R"({"state": [)" + state_groups + R"(], "action": [{"mode": "identity", "min": [0]}]})";
}

TEST(Normalizer, MinMaxMapsRangeToPlusMinusOne) {
  auto s = mustParse(wrap(R"({"name":"arm","mode":"min_max","min":[-2, 0],"max":[2, 10]})"));
  ASSERT_EQ(s.state.dim(), 2u);
  EXPECT_FLOAT_EQ(s.state.normalizeOne(0, -2.0f), -1.0f);
  EXPECT_FLOAT_EQ(s.state.normalizeOne(0, 2.0f), 1.0f);
  EXPECT_FLOAT_EQ(s.state.normalizeOne(1, 5.0f), 0.0f);
  EXPECT_FLOAT_EQ(s.state.normalizeOne(1, 20.0f), 3.0f);  // no clip configured
  EXPECT_FLOAT_EQ(s.state.unnormalizeOne(1, 0.5f), 7.5f);
  EXPECT_NEAR(s.state.unnormalizeOne(0, s.state.normalizeOne(0, 0.7f)), 0.7f, 1e-6f);
}

TEST(Normalizer, PercentileUsesQ01Q99) {
  auto s = mustParse(wrap(
      R"({"mode":"percentile","min":[-100],"max":[100],"q01":[-1],"q99":[3],"mean":[0],"std":[1]})"));
  EXPECT_FLOAT_EQ(s.state.normalizeOne(0, 1.0f), 0.0f);
  EXPECT_FLOAT_EQ(s.state.normalizeOne(0, 3.0f), 1.0f);
  EXPECT_FLOAT_EQ(s.state.unnormalizeOne(0, -1.0f), -1.0f);
}

TEST(Normalizer, MeanStd) {
  auto s = mustParse(wrap(R"({"mode":"mean_std","mean":[1.0],"std":[0.5]})"));
  EXPECT_FLOAT_EQ(s.state.normalizeOne(0, 2.0f), 2.0f);
  EXPECT_FLOAT_EQ(s.state.unnormalizeOne(0, -2.0f), 0.0f);
}

TEST(Normalizer, DegenerateRangesDoNotDivideByZero) {
  auto s = mustParse(wrap(R"({"mode":"min_max","min":[0.3],"max":[0.3]},)"
                          R"({"mode":"mean_std","mean":[4.0],"std":[0.0]},)"
                          R"({"mode":"percentile","q01":[1.0],"q99":[1.0000001]})"));
  for (std::size_t j = 0; j < 3; ++j) {
    const float y = s.state.normalizeOne(j, 123.0f);
    EXPECT_EQ(y, 0.0f) << j;
  }
  EXPECT_EQ(s.state.unnormalizeOne(0, 0.7f), 0.3f);
  EXPECT_EQ(s.state.unnormalizeOne(1, -5.0f), 4.0f);
  EXPECT_EQ(s.state.unnormalizeOne(2, 1.0f), 1.0f);
}

TEST(Normalizer, ClipAppliesBothWays) {
  auto s = mustParse(wrap(R"({"mode":"min_max","clip":1.0,"min":[0],"max":[1]},)"
                          R"({"mode":"mean_std","clip":3,"mean":[0],"std":[1]})"));
  EXPECT_EQ(s.state.normalizeOne(0, 5.0f), 1.0f);
  EXPECT_EQ(s.state.normalizeOne(0, -5.0f), -1.0f);
  EXPECT_EQ(s.state.unnormalizeOne(0, 1.7f), 1.0f);  // stays inside [min, max]
  EXPECT_EQ(s.state.normalizeOne(1, 10.0f), 3.0f);
  EXPECT_EQ(s.state.unnormalizeOne(1, -9.0f), -3.0f);
}

TEST(Normalizer, PadsToModelWidthAndSlicesBack) {
  auto s = mustParse(wrap(R"({"mode":"min_max","min":[0,0],"max":[2,4]})"));
  const std::vector<float> in = {1.0f, 4.0f};
  std::vector<float> padded(5, 9.0f);
  s.state.normalizePadded(in, padded);
  EXPECT_EQ(padded, (std::vector<float>{0.0f, 1.0f, 0.0f, 0.0f, 0.0f}));
  const std::vector<float> model_out = {0.0f, -1.0f, 0.5f, 0.5f, 0.5f};
  std::vector<float> phys(2, -7.0f);
  s.state.unnormalize(model_out, phys);
  EXPECT_EQ(phys, (std::vector<float>{1.0f, 0.0f}));
}

TEST(Normalizer, GroupsConcatenateInOrder) {
  auto s = mustParse(R"({"state": [{"mode":"identity","min":[0,0]}],
      "action": [{"name":"arm","mode":"min_max","min":[0],"max":[2]},
                 {"name":"grip","mode":"mean_std","mean":[10, 20],"std":[2, 4]}]})");
  ASSERT_EQ(s.action.dim(), 3u);
  EXPECT_FLOAT_EQ(s.action.normalizeOne(0, 2.0f), 1.0f);
  EXPECT_FLOAT_EQ(s.action.normalizeOne(2, 24.0f), 1.0f);
  EXPECT_FLOAT_EQ(s.state.normalizeOne(1, 3.5f), 3.5f);
}

void expectBad(const std::string& json, const std::string& needle) {
  auto s = NormalizationStats::fromJson(json, "stats.json");
  ASSERT_FALSE(s.ok()) << needle;
  EXPECT_NE(s.error().find(needle), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("stats.json"), std::string::npos) << s.error();
}

TEST(Normalizer, StatsFileErrorsNameTheCause) {
  expectBad(R"({"state": []})", "missing \"action\"");
  expectBad(wrap(R"({"name":"arm","mode":"bogus","min":[0]})"), "unknown mode \"bogus\"");
  expectBad(wrap(R"({"name":"arm","mode":"min_max","min":[0, 1],"max":[1]})"),
            "(\"arm\"): \"max\" has 1 entries");
  expectBad(wrap(R"({"mode":"mean_std","min":[0]})"), "needs \"mean\" and \"std\"");
  expectBad(wrap(R"({"mode":"min_max","min":[0],"max":[1],"clip":-1})"), "\"clip\"");
  expectBad(wrap(R"({"mode":"min_max","min":["a"],"max":[1]})"), "non-number");
  expectBad("{", "invalid JSON");
  auto missing = NormalizationStats::load("/nonexistent/stats.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("/nonexistent/stats.json"), std::string::npos);
}

}  // namespace
}  // namespace drift::policy
