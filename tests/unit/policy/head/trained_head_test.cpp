// The committed trained heads load in the C++ head, and for observation tokens computed here
// it returns the chunks the PyTorch reference returned when the model was trained
// (<model>/check.json), finite, with the prefix copied: models/sim-demo with tokens from
// docs/sim_features.md, models/mujoco-pick with tokens from docs/mujoco_features.md (the same
// cosine formula on the cube's observation vector).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "policy/head/drifov_head.hpp"
#include "policy/head/head_config.hpp"
#include "policy/head/safetensors.hpp"
#include "policy/head/strict_json.hpp"
#include "tests/support/float_compare.hpp"
#include "tests/support/test_config.hpp"

namespace drift::policy {
namespace {

// check.json was written by PyTorch on the training machine; this runs on any CPU and
// kernel path. Longest dot product: ffn_dim = 256 (train_config.json), 4 blocks; 2e-5 of
// the chunk's scale (~170 eps) is well above the float32 rounding seen on every path and
// far below what a wrong weight, token or mask does to a chunk (>1e-2 rad).
constexpr drift::test::ScaledTolerance kTolerance{2e-5f, 256};

// docs/sim_features.md, in double precision, stored as float.
std::vector<float> simTokens(const std::vector<double>& goal, int vl_dim, int task_id,
                             int image_tokens, int text_tokens) {
  std::vector<float> tok(static_cast<std::size_t>((image_tokens + text_tokens) * vl_dim));
  for (int t = 0; t < image_tokens; ++t) {
    for (int i = 0; i < vl_dim; ++i) {
      const double n1 = static_cast<double>(t * vl_dim + i) + 1.0;
      double sum = 0.0;
      for (std::size_t j = 0; j < goal.size(); ++j) {
        sum += std::sin(12.9898 * n1 + 78.233 * static_cast<double>(j + 1)) * goal[j];
      }
      const double f = 0.5 + 1.5 * (0.5 + 0.5 * std::sin(4.1414 * n1));
      const double phi = 3.14159265 * std::sin(2.7183 * n1);
      tok[static_cast<std::size_t>(t * vl_dim + i)] = static_cast<float>(std::cos(f * sum + phi));
    }
  }
  for (int t = 0; t < text_tokens; ++t) {
    for (int i = 0; i < vl_dim; ++i) {
      tok[static_cast<std::size_t>((image_tokens + t) * vl_dim + i)] =
          static_cast<float>(std::sin(0.5 * (task_id + 1) * (i + 1) + 1.3 * (t + 1)));
    }
  }
  return tok;
}

std::vector<double> numbers(const Json& v) {
  std::vector<double> out;
  for (const auto& x : v) {
    if (x.is_array()) {
      for (const auto& y : x)
        out.push_back(y.get<double>());
    } else {
      out.push_back(x.get<double>());
    }
  }
  return out;
}

// Loads <repo>/models/<model>: check.json and the head.
class TrainedHeadFixture : public ::testing::Test {
 protected:
  explicit TrainedHeadFixture(const char* model) : model_(model) {}

  void SetUp() override {
    dir_ = test::sourceDir() + "/models/" + model_;
    std::ifstream f(dir_ + "/check.json");
    ASSERT_TRUE(f) << dir_ << "/check.json";
    std::stringstream ss;
    ss << f.rdbuf();
    auto parsed = parseStrictJson(ss.str(), "check.json");
    ASSERT_TRUE(parsed.ok()) << parsed.error();
    check_ = std::move(parsed.value());
    HeadLoadOptions opt;
    opt.weights_path = dir_ + "/head.safetensors";
    opt.stats_path = dir_ + "/stats.json";
    auto head = DrifOvHead::load(opt);
    ASSERT_TRUE(head.ok()) << head.error();
    head_ = std::make_unique<DrifOvHead>(std::move(head.value()));
  }

  std::string model_;
  std::string dir_;
  Json check_;
  std::unique_ptr<DrifOvHead> head_;
};

class TrainedHead : public TrainedHeadFixture {
 protected:
  TrainedHead() : TrainedHeadFixture("sim-demo") {}
};

TEST_F(TrainedHead, DimensionsMatchTheSimArm) {
  const HeadDims& d = head_->dims();
  EXPECT_EQ(d.state_dim, 6);
  EXPECT_EQ(d.action_dim, 6);
  EXPECT_EQ(d.horizon, 40);  // config/sim.yaml queue.horizon
  EXPECT_TRUE(d.prefix_conditioning);
}

// Overlap-aware training (tools/reference/train/demo.yaml, docs/training.md) draws L in
// 0 .. H-1 and the execution offset in 0 .. L: every shipped head states H - 1.
TEST(ShippedHeads, StateTheLargestTrainedOffset) {
  for (const char* m : {"sim-demo", "sim-demo-self", "sim-demo-mse", "mujoco-pick",
                        "mujoco-pick-mse", "mujoco-pick-self"}) {
    auto f = SafetensorsFile::open(test::sourceDir() + "/models/" + m + "/head.safetensors");
    ASSERT_TRUE(f.ok()) << f.error();
    auto c = parseHeadConfig(f->metadata(), m);
    ASSERT_TRUE(c.ok()) << c.error();
    EXPECT_EQ(c->max_offset_steps, c->horizon - 1) << m;
    EXPECT_EQ(c->max_offset_steps, 39) << m;
  }
}

TEST(HeadMetadata, MaxOffsetIsOptionalAndBoundedByTheHorizon) {
  auto f = SafetensorsFile::open(test::sourceDir() + "/models/sim-demo/head.safetensors");
  ASSERT_TRUE(f.ok()) << f.error();
  std::map<std::string, std::string> md = f->metadata();
  md.erase("max_offset_steps");
  auto old = parseHeadConfig(md, "old export");
  ASSERT_TRUE(old.ok()) << old.error();
  EXPECT_EQ(old->max_offset_steps, -1);  // not stated: the worker falls back (warning)
  md["max_offset_steps"] = "40";         // = H: an offset the chunk does not have
  auto bad = parseHeadConfig(md, "bad export");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("max_offset_steps"), std::string::npos) << bad.error();
  md["max_offset_steps"] = "12";
  auto ok = parseHeadConfig(md, "export");
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(ok->max_offset_steps, 12);
}

TEST_F(TrainedHead, StatesItsTrainedOffsetInItsDimensions) {
  EXPECT_EQ(head_->dims().max_offset_steps, 39);
}

// Runs every case of check.json through the head: tokens from `obs_key` (the goal for the sim
// source, the cube's observation vector for the mujoco source) with the sim token formula.
void expectMatchesCheck(DrifOvHead& head, const Json& check, const char* obs_key,
                        const drift::test::ScaledTolerance& tol) {
  const HeadDims& d = head.dims();
  const int img = static_cast<int>(check["image_tokens"].get<double>());
  const int txt = static_cast<int>(check["text_tokens"].get<double>());
  const int task = static_cast<int>(check["task_id"].get<double>());
  const auto& cases = check["cases"];
  ASSERT_EQ(cases.size(), 2u);
  std::uint64_t seq = 1;
  for (const auto& c : cases) {
    const std::string name = c["name"].get<std::string>();
    const auto obs = numbers(c[obs_key]);
    const auto state_d = numbers(c["state"]);
    const auto prefix_d = numbers(c["prefix"]);
    const auto expected = numbers(c["expected"]);
    const int L = static_cast<int>(c["prefix_len"].get<double>());
    ASSERT_EQ(state_d.size(), static_cast<std::size_t>(d.state_dim)) << name;
    ASSERT_EQ(prefix_d.size(), static_cast<std::size_t>(L * d.action_dim)) << name;
    const auto tokens = simTokens(obs, d.vl_dim, task, img, txt);
    std::vector<std::uint8_t> is_image(static_cast<std::size_t>(img + txt), 0);
    for (int t = 0; t < img; ++t)
      is_image[static_cast<std::size_t>(t)] = 1;
    std::vector<std::uint8_t> valid(is_image.size(), 1);
    std::vector<float> state(state_d.begin(), state_d.end());
    std::vector<float> prefix(prefix_d.begin(), prefix_d.end());
    std::vector<float> out(static_cast<std::size_t>(d.horizon * d.action_dim), NAN);
    HeadRequest req;
    req.vl_tokens = tokens;
    req.is_image = is_image;
    req.token_valid = valid;
    req.feature_seq = seq++;
    req.state = state;
    req.prefix = prefix;
    req.prefix_len = L;
    req.offset = static_cast<int>(c["offset"].get<double>());
    ASSERT_EQ(head.predict(req, out), HeadStatus::kOk) << name;
    ASSERT_EQ(expected.size(), out.size()) << name;
    for (std::size_t k = 0; k < out.size(); ++k)
      ASSERT_TRUE(std::isfinite(out[k])) << name << " " << k;
    const std::vector<float> ref(expected.begin(), expected.end());
    const drift::test::Closeness cl = drift::test::closeness(out, ref, tol);
    std::printf("[ parity   ] %-14s max |C++ - PyTorch| = %.3g, max|ref| = %.3g, bound %.3g\n",
                name.c_str(), static_cast<double>(cl.max_err), static_cast<double>(cl.scale),
                static_cast<double>(cl.bound));
    EXPECT_TRUE(drift::test::allCloseScaled(out, ref, tol)) << name;
    for (std::size_t k = 0; k < prefix.size(); ++k)
      EXPECT_EQ(out[k], prefix[k]) << name;
  }
}

TEST_F(TrainedHead, MatchesTheReferenceOnSimTokens) {
  expectMatchesCheck(*head_, check_, "goal", kTolerance);
}

TEST_F(TrainedHead, FirstChunkHeadsForTheGoal) {
  // From the sim's initial pose with the scene at goal 0, the chunk's last row (0.8 s into a
  // ~2.5 s move) is closer to goal 0 than the start: the shipped weights are trained, not
  // random. (The expert's own chunk ends at about 0.82 of the start distance.)
  const auto& c = check_["cases"][0];
  const auto goal = numbers(c["goal"]);
  const auto state = numbers(c["state"]);
  const auto expected = numbers(c["expected"]);
  const int H = head_->dims().horizon;
  double d0 = 0.0;
  double d1 = 0.0;
  for (std::size_t j = 0; j < goal.size(); ++j) {
    d0 += (state[j] - goal[j]) * (state[j] - goal[j]);
    const double last = expected[static_cast<std::size_t>(H - 1) * goal.size() + j];
    d1 += (last - goal[j]) * (last - goal[j]);
  }
  EXPECT_LT(std::sqrt(d1), 0.95 * std::sqrt(d0));
}

// models/mujoco-pick (tools/reference/train/mujoco.yaml): 2 blocks, ffn_dim 128 — shorter dot
// products than the sim head's, so the same relative bound is at least as loose in eps.
constexpr drift::test::ScaledTolerance kMujocoTolerance{2e-5f, 128};

// docs/mujoco_features.md: the observation vector of a cube pose [x y z qw qx qy qz].
std::vector<double> mujocoObs(const std::vector<double>& p) {
  const double w = p[3];
  const double x = p[4];
  const double y = p[5];
  const double z = p[6];
  const double yaw4 = 4.0 * std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  std::vector<double> o = {(p[0] - 0.45) / 0.2, (p[1] + 0.2) / 0.2, (p[2] - 0.42) / 0.1,
                           std::sin(yaw4), std::cos(yaw4)};
  for (double& v : o)
    v = std::nearbyint(v * 4096.0) / 4096.0;
  return o;
}

class TrainedMujocoHead : public TrainedHeadFixture {
 protected:
  TrainedMujocoHead() : TrainedHeadFixture("mujoco-pick") {}
};

TEST_F(TrainedMujocoHead, DimensionsMatchThePickArm) {
  const HeadDims& d = head_->dims();
  EXPECT_EQ(d.state_dim, 7);  // config/mujoco-pick.yaml: 6 arm joints + gripper
  EXPECT_EQ(d.action_dim, 7);
  EXPECT_EQ(d.horizon, 40);  // queue.horizon
  EXPECT_TRUE(d.prefix_conditioning);
  EXPECT_EQ(d.max_offset_steps, 39);
  EXPECT_EQ(check_["features"].get<std::string>(), "mujoco");
}

// The observation vector check.json's tokens were made from is the spec's function of the
// recorded cube pose (one quantum of slack: libm and numpy may round sin/cos differently by
// an ulp, which can move a value across a rounding boundary; a wrong formula is off by more).
TEST_F(TrainedMujocoHead, ObservationVectorFollowsTheSpec) {
  for (const auto& c : check_["cases"]) {
    const auto pose = numbers(c["cube_pose"]);
    const auto obs = numbers(c["obs"]);
    ASSERT_EQ(pose.size(), 7u);
    ASSERT_EQ(obs.size(), 5u);
    const auto mine = mujocoObs(pose);
    for (std::size_t i = 0; i < obs.size(); ++i)
      EXPECT_NEAR(mine[i], obs[i], 1.0 / 4096.0 + 1e-12) << i;
  }
}

TEST_F(TrainedMujocoHead, MatchesTheReferenceOnMujocoTokens) {
  expectMatchesCheck(*head_, check_, "obs", kMujocoTolerance);
}

}  // namespace
}  // namespace drift::policy
