// policy.features: defaults, every source, and malformed sections (key path and line).
#include <gtest/gtest.h>

#include "policy/features/feature_config.hpp"
#include "policy/worker/worker_config.hpp"
#include "tests/support/test_config.hpp"

namespace drift::policy {
namespace {

std::string withPolicy(const std::string& policy, const std::string& extra = "") {
  std::string y = test::smallConfigYaml();
  y = y.substr(0, y.find("policy:"));
  return y + extra + policy;
}

const std::string kCameras = "cameras:\n  - {name: front, source: {type: pattern}, fps: 30}\n";

Result<FeatureSourceConfig> parse(const std::string& yaml) {
  auto c = config::parseConfig(yaml, "f.yaml");
  if (!c) return makeError(c.error());
  return c->policy.features;
}

TEST(FeatureConfig, AbsentIsSimWithDefaults) {
  auto f = parse(withPolicy("policy: {source: external}\n"));
  ASSERT_TRUE(f.ok()) << f.error();
  EXPECT_EQ(f->kind, FeatureSourceKind::kSim);
  EXPECT_EQ(f->image_tokens, 4);
  EXPECT_EQ(f->text_tokens, 2);
  EXPECT_FALSE(f->usesBoards());
  EXPECT_EQ(f->observation_board, "/drift-test.obs");
  EXPECT_EQ(f->feature_board, "/drift-test.feat");
}

TEST(FeatureConfig, BuiltinWithCameras) {
  auto f =
      parse(withPolicy("policy:\n  source: external\n  features:\n    source: builtin\n"
                       "    instruction: pick the red cube\n    max_observation_age_s: 0.5\n"
                       "    max_tokens: 40\n    builtin: {weights: enc.safetensors, "
                       "rate_hz: 5}\n",
                       kCameras));
  ASSERT_TRUE(f.ok()) << f.error();
  EXPECT_EQ(f->kind, FeatureSourceKind::kBuiltin);
  EXPECT_EQ(f->instruction, "pick the red cube");
  EXPECT_DOUBLE_EQ(f->max_observation_age_s, 0.5);
  EXPECT_EQ(f->max_tokens, 40U);
  EXPECT_DOUBLE_EQ(f->encoder_rate_hz, 5.0);
  EXPECT_NE(f->encoder_weights.find("enc.safetensors"), std::string::npos);
  EXPECT_TRUE(f->usesBoards());
}

TEST(FeatureConfig, DdsKeys) {
  auto f =
      parse(withPolicy("policy:\n  source: external\n  features:\n    source: dds\n"
                       "    dds: {domain: 7, topic_prefix: lab, robot: arm1}\n",
                       kCameras));
  ASSERT_TRUE(f.ok()) << f.error();
  EXPECT_EQ(f->dds.domain, 7U);
  EXPECT_EQ(f->dds.topic_prefix, "lab");
  EXPECT_EQ(f->dds.robot, "arm1");
}

struct Bad {
  const char* name;
  std::string policy;
  std::string extra;
  const char* expect;  // substring of the message
};

TEST(FeatureConfig, MalformedSectionsNameTheKey) {
  const std::vector<Bad> cases = {
      {"camera source without cameras", "policy:\n  source: external\n  features: {source: shm}\n",
       "", "needs cameras"},
      {"unknown source", "policy:\n  source: external\n  features: {source: webcam}\n", kCameras,
       "policy.features.source"},
      {"builtin without weights", "policy:\n  source: external\n  features: {source: builtin}\n",
       kCameras, "builtin section"},
      {"unknown key", "policy:\n  source: external\n  features: {source: shm, colour: red}\n",
       kCameras, "colour"},
      {"bad board name",
       "policy:\n  source: external\n  features: {source: shm, feature_board: feat}\n", kCameras,
       "policy.features.feature_board"},
      {"boards collide",
       "policy:\n  source: external\n  features: {source: shm, feature_board: /x, "
       "observation_board: /x}\n",
       kCameras, "must differ"},
      {"age out of range",
       "policy:\n  source: external\n  features: {source: shm, max_observation_age_s: -1}\n",
       kCameras, "max_observation_age_s"},
      {"sim tokens", "policy:\n  source: external\n  features: {source: sim, image_tokens: 0}\n",
       "", "image_tokens >= 1"},
      {"dds section with shm",
       "policy:\n  source: external\n  features: {source: shm, dds: {domain: 1}}\n", kCameras,
       "only read with source 'dds'"},
      {"long instruction",
       "policy:\n  source: external\n  features: {source: shm, instruction: " +
           std::string(300, 'a') + "}\n",
       kCameras, "255 bytes"},
  };
  for (const Bad& b : cases) {
    auto f = parse(withPolicy(b.policy, b.extra));
    ASSERT_FALSE(f.ok()) << b.name;
    EXPECT_NE(f.error().find(b.expect), std::string::npos) << b.name << ": " << f.error();
    EXPECT_NE(f.error().find("f.yaml:"), std::string::npos) << b.name << ": " << f.error();
  }
}

TEST(FeatureConfig, OldLocationUnderBuiltinIsAnErrorThatSaysWhere) {
  auto c = config::parseConfig(
      withPolicy("policy:\n  source: builtin\n  builtin:\n    planner: scripted\n"
                 "    features: {image_tokens: 4}\n    scene: {goals: [[0, 0, 0]]}\n"),
      "f.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("moved to policy.features"), std::string::npos) << c.error();
}

TEST(FeatureConfig, SceneOptionalOnlyWithCameraFeatures) {
  auto sim = config::parseConfig(
      withPolicy("policy:\n  source: builtin\n  builtin: {planner: scripted}\n"), "f.yaml");
  ASSERT_FALSE(sim.ok());
  EXPECT_NE(sim.error().find("scene is required"), std::string::npos) << sim.error();
}

}  // namespace
}  // namespace drift::policy
