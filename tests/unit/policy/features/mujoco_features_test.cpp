// policy.features.source mujoco (docs/mujoco_features.md): the C++ tokens against the Python
// mirror (tools/reference/train/mujoco_features.py, run by /usr/bin/python3) on a few cube
// poses, the provider's sequence numbers on a real truth board, and the config errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "policy/features/mujoco_features.hpp"
#include "tests/support/test_config.hpp"

namespace drift::policy {
namespace {

struct Pose {
  std::array<double, 3> p;
  std::array<double, 4> q;
};

// On the table at the start region's corners and centre, yawed both ways; lifted and carried;
// tipped over (a quaternion with x, y parts); at the target.
const std::vector<Pose> kPoses = {
    {{0.45, 0.15, 0.42}, {1.0, 0.0, 0.0, 0.0}},
    {{0.38, 0.08, 0.42}, {std::cos(0.3), 0.0, 0.0, std::sin(0.3)}},
    {{0.52, 0.22, 0.4201}, {std::cos(-0.29), 0.0, 0.0, std::sin(-0.29)}},
    {{0.47, 0.02, 0.5312}, {0.9238795325112867, 0.0, 0.0, 0.3826834323650898}},
    {{0.40, -0.21, 0.44}, {0.8, 0.36, 0.0, 0.48}},
    {{0.4498, -0.2004, 0.41999}, {0.5247297, 0.0, 0.0, -0.8512689}},
};

constexpr int kVlDim = 24;
constexpr int kImg = 3;
constexpr int kTxt = 2;

// The mirror's observations and tokens, one line per pose: 5 observation values, then the
// tokens, in repr (17 significant digits).
std::vector<std::vector<double>> pythonMirror() {
  std::ostringstream py;
  py << "import sys\nsys.path.insert(0, '" << test::sourceDir()
     << "/tools/reference/train')\nimport mujoco_features as m\nposes = [";
  py.precision(17);
  for (const Pose& x : kPoses) {
    py << "("
       << "[" << x.p[0] << "," << x.p[1] << "," << x.p[2] << "],[" << x.q[0] << "," << x.q[1] << ","
       << x.q[2] << "," << x.q[3] << "]),";
  }
  py << "]\nfor p, q in poses:\n  o = m.mujoco_obs(p, q)\n  t, _, _ = m.mujoco_tokens(p, q, "
     << kVlDim << ", " << kImg << ", " << kTxt
     << ")\n  print(' '.join(repr(float(v)) for v in list(o) + list(t.reshape(-1))))\n";
  const std::string path =
      test::binaryDir() + "/mujoco_features_mirror_" + std::to_string(::getpid()) + ".py";
  FILE* f = std::fopen(path.c_str(), "w");
  EXPECT_NE(f, nullptr);
  const std::string s = py.str();
  std::fwrite(s.data(), 1, s.size(), f);
  std::fclose(f);
  FILE* p = ::popen(("/usr/bin/python3 " + path).c_str(), "r");
  EXPECT_NE(p, nullptr);
  std::vector<std::vector<double>> rows;
  std::string out;
  char buf[4096];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0)
    out.append(buf, n);
  EXPECT_EQ(::pclose(p), 0) << out;
  std::remove(path.c_str());
  std::istringstream lines(out);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream vals(line);
    std::vector<double> r;
    double v = 0;
    while (vals >> v)
      r.push_back(v);
    rows.push_back(r);
  }
  return rows;
}

TEST(MujocoFeatures, TokensMatchThePythonMirror) {
  const auto rows = pythonMirror();
  ASSERT_EQ(rows.size(), kPoses.size());
  const size_t s = kImg + kTxt;
  std::vector<float> tok(s * kVlDim);
  std::vector<uint8_t> img(s), valid(s);
  for (size_t i = 0; i < kPoses.size(); ++i) {
    const MujocoObs o = mujocoObservation(kPoses[i].p, kPoses[i].q);
    ASSERT_EQ(rows[i].size(), kMujocoObsDim + tok.size()) << "pose " << i;
    for (int k = 0; k < kMujocoObsDim; ++k) {
      // Exact: the same IEEE operations on the same doubles, then rounding to 1/4096 (only
      // atan2/sin/cos are libm's vs numpy's, within an ulp, far from a rounding boundary at
      // these poses).
      EXPECT_EQ(o[k], rows[i][k]) << "pose " << i << " obs " << k;
    }
    encodeMujocoFeatures(o, kImg, kTxt, kVlDim, tok, img, valid);
    for (size_t j = 0; j < tok.size(); ++j) {
      // Tokens are cosines in [-1, 1]: the phase (|f * dot + phi| < 25) is summed in a different
      // order (numpy's matrix product vs the C++ loop) and libm's sin/cos may differ from
      // numpy's by an ulp of the double, i.e. ~1e-14 after the cosine: far below one float32
      // ulp at 1.0 (FLT_EPSILON). Two of those allow for the float rounding falling either way.
      EXPECT_NEAR(tok[j], rows[i][kMujocoObsDim + j], 2 * FLT_EPSILON)
          << "pose " << i << " value " << j;
    }
    for (size_t t = 0; t < s; ++t) {
      EXPECT_EQ(img[t], t < kImg ? 1 : 0);
      EXPECT_EQ(valid[t], 1);
    }
  }
}

TEST(MujocoFeatures, ObservationIsQuarterTurnSymmetricAndScaled) {
  const std::array<double, 3> p{0.45, 0.15, 0.52};
  const double yaw = 0.3;
  const MujocoObs a =
      mujocoObservation(p, std::array<double, 4>{std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)});
  const double y2 = yaw + M_PI / 2;
  const MujocoObs b =
      mujocoObservation(p, std::array<double, 4>{std::cos(y2 / 2), 0, 0, std::sin(y2 / 2)});
  EXPECT_EQ(a, b);
  EXPECT_EQ(a[0], 0.0);
  EXPECT_EQ(a[1], 1.75);  // (0.15 + 0.2) / 0.2
  EXPECT_EQ(a[2], 1.0);   // 0.1 m above resting
  EXPECT_NEAR(a[3], std::sin(4 * yaw), 1.0 / 4096);
  EXPECT_NEAR(a[4], std::cos(4 * yaw), 1.0 / 4096);
}

TEST(MujocoFeatures, ProviderReadsTheBoardAndCountsChanges) {
  hal::TruthBoard board;
  FeatureSourceConfig f;
  f.kind = FeatureSourceKind::kMujoco;
  f.image_tokens = kImg;
  f.text_tokens = kTxt;
  MujocoFeatures src(board, f, kVlDim);
  FeatureView v;
  EXPECT_EQ(src.acquire(0, v), FeatureGate::kNoFeatures);  // nothing published yet

  hal::SceneTruth t;
  t.cube_pos = {0.45, 0.15, 0.42};
  t.cube_quat = {1, 0, 0, 0};
  board.writeFromRT(t);
  ASSERT_EQ(src.acquire(0, v), FeatureGate::kOk);
  EXPECT_EQ(v.feature_seq, 1U);
  EXPECT_EQ(v.obs_step, -1);  // the request's step
  ASSERT_EQ(v.tokens.size(), static_cast<size_t>((kImg + kTxt) * kVlDim));
  std::vector<float> want(v.tokens.size());
  std::vector<uint8_t> img(kImg + kTxt), valid(kImg + kTxt);
  encodeMujocoFeatures(mujocoObservation(t.cube_pos, t.cube_quat), kImg, kTxt, kVlDim, want, img,
                       valid);
  for (size_t j = 0; j < want.size(); ++j)
    ASSERT_EQ(v.tokens[j], want[j]) << j;

  // Solver jitter below the 1/4096 quantum (2e-6 m): the same features, the K/V cache is kept.
  t.cube_pos[0] += 2e-6;
  t.cube_pos[2] -= 1e-6;
  board.writeFromRT(t);
  ASSERT_EQ(src.acquire(0, v), FeatureGate::kOk);
  EXPECT_EQ(v.feature_seq, 1U);
  // Lifted by 1 cm: new features.
  t.cube_pos[2] += 0.01;
  board.writeFromRT(t);
  ASSERT_EQ(src.acquire(0, v), FeatureGate::kOk);
  EXPECT_EQ(v.feature_seq, 2U);
  EXPECT_NE(v.tokens[0], want[0]);
  EXPECT_NE(src.statsJson().find("\"encodings\":2"), std::string::npos) << src.statsJson();
}

// config/mujoco-pick.yaml with another policy section.
Result<config::Config> pickWith(const std::string& policy) {
  std::FILE* f = std::fopen((test::sourceDir() + "/config/mujoco-pick.yaml").c_str(), "r");
  EXPECT_NE(f, nullptr);
  std::string y;
  char buf[4096];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0)
    y.append(buf, n);
  std::fclose(f);
  y = y.substr(0, y.find("\npolicy:") + 1) + policy + "telemetry: {status_period_s: 1.0}\n";
  return config::parseConfig(y, test::sourceDir() + "/config/mujoco-test.yaml");
}

TEST(MujocoFeaturesConfig, ParsesWithHalMujoco) {
  auto c = pickWith(
      "policy:\n  source: external\n  features: {source: mujoco, image_tokens: 3, "
      "text_tokens: 1}\n");
  ASSERT_TRUE(c.ok()) << c.error();
  const FeatureSourceConfig& f = c->policy.features;
  EXPECT_EQ(f.kind, FeatureSourceKind::kMujoco);
  EXPECT_EQ(f.image_tokens, 3);
  EXPECT_EQ(f.text_tokens, 1);
  EXPECT_FALSE(f.usesBoards());
  EXPECT_STREQ(toString(f.kind), "mujoco");
}

TEST(MujocoFeaturesConfig, ErrorsNameTheKeyAndLine) {
  // Another HAL (the small test config is hal.type sim): the key and the line of the value.
  std::string y = test::smallConfigYaml();
  y = y.substr(0, y.find("policy:")) +
      "policy:\n  source: external\n  features:\n    source: mujoco\n";
  const int line = static_cast<int>(std::count(y.begin(), y.end(), '\n'));  // the last line
  auto sim = config::parseConfig(y, "f.yaml");
  ASSERT_FALSE(sim.ok());
  EXPECT_NE(sim.error().find("policy.features.source"), std::string::npos) << sim.error();
  EXPECT_NE(sim.error().find("needs hal.type mujoco"), std::string::npos) << sim.error();
  EXPECT_NE(sim.error().find("f.yaml:" + std::to_string(line)), std::string::npos) << sim.error();
  const struct {
    const char* policy;
    const char* expect;
  } bad[] = {
      {"policy:\n  source: external\n  features: {source: mujoco, image_tokens: 0}\n",
       "image_tokens >= 1"},
      {"policy:\n  source: external\n  features: {source: mujoco, text_tokens: -1}\n",
       "text_tokens >= 0"},
      {"policy:\n  source: external\n  features: {source: mujoco, max_tokens: 8}\n", "max_tokens"},
  };
  for (const auto& b : bad) {
    auto c = pickWith(b.policy);
    ASSERT_FALSE(c.ok()) << b.policy;
    EXPECT_NE(c.error().find(b.expect), std::string::npos) << c.error();
    EXPECT_NE(c.error().find("mujoco-test.yaml:"), std::string::npos) << c.error();
  }
}

}  // namespace
}  // namespace drift::policy
