// The SIGHUP diff: every changed key path of the file is either applied (one of the live keys)
// or refused by its path — cameras and policy.features included.
#include "daemon/config_reload.hpp"

#include <gtest/gtest.h>

#include "tests/support/test_config.hpp"

namespace drift::daemon {
namespace {

const std::string kVision =
    "cameras:\n  - {name: front, source: {type: pattern}, fps: 30}\n"
    "telemetry: {status_period_s: 1.0}\n";

config::Config load(const std::string& yaml) {
  auto c = config::parseConfig(yaml, "/cfg/r.yaml");
  EXPECT_TRUE(c.ok()) << c.error();
  return c.ok() ? c.value() : config::Config{};
}

std::string withFeatures(const std::string& features) {
  std::string y = test::smallConfigYaml();
  const std::string from = "policy: {source: external}";
  y.replace(y.find(from), from.size(), "policy:\n  source: external\n  features: " + features);
  return y + kVision;
}

TEST(ConfigReload, ChangedCameraFpsIsRefusedByItsPath) {
  const auto a = load(withFeatures("{source: shm}"));
  std::string y = withFeatures("{source: shm}");
  y.replace(y.find("fps: 30"), 7, "fps: 15");
  const auto plan = planReload(a, load(y));
  EXPECT_TRUE(plan.applied.empty());
  EXPECT_EQ(plan.refused, (std::vector<std::string>{"cameras[0].fps"}));
}

TEST(ConfigReload, FeaturesChangesAreRefusedAndLiveKeysApplied) {
  auto running = load(withFeatures("{source: shm, max_tokens: 64}"));
  std::string y = withFeatures("{source: shm, max_tokens: 32, instruction: pick}");
  y.replace(y.find("status_period_s: 1.0"), 20, "status_period_s: 0.25");
  y += "logging: {level: debug}\n";
  const auto loaded = load(y);
  const auto plan = planReload(running, loaded);
  EXPECT_EQ(plan.applied, (std::vector<std::string>{"logging.level", "telemetry.status_period_s"}));
  EXPECT_EQ(plan.refused, (std::vector<std::string>{"policy.features.instruction",
                                                    "policy.features.max_tokens"}));
  applyLive(plan, loaded, running);
  EXPECT_EQ(running.logging.level, config::LogLevelSetting::kDebug);
  EXPECT_DOUBLE_EQ(running.telemetry.status_period_s, 0.25);
  // Refused keys keep their running values.
  EXPECT_EQ(running.policy.features.max_tokens, 64U);
  EXPECT_EQ(running.policy.features.instruction, "");
}

TEST(ConfigReload, AddedRemovedAndEquivalentKeys) {
  const auto a = load(withFeatures("{source: shm}"));
  std::string y = withFeatures("{source: shm}");
  // 30 and 30.0 are the same value; an added camera shows every key of it; a removed key too.
  y.replace(y.find("fps: 30"), 7, "fps: 30.0");
  y.replace(y.find("  - {name: front"), 0, "  - {name: side, source: {type: pattern}}\n");
  y.replace(y.find("status_period_s: 1.0"), 20, "");
  const auto plan = planReload(a, load(y));
  EXPECT_EQ(plan.applied, (std::vector<std::string>{"telemetry.status_period_s"}));
  // The list shifted: index 0 is now 'side' (no fps), index 1 is 'front'.
  EXPECT_EQ(plan.refused,
            (std::vector<std::string>{"cameras[0].fps", "cameras[0].name", "cameras[1].fps",
                                      "cameras[1].name", "cameras[1].source.type"}));
  EXPECT_TRUE(planReload(a, a).applied.empty());
  EXPECT_TRUE(planReload(a, a).refused.empty());
}

TEST(ConfigReload, TheLiveListIsExactlyTheDocumentedOne) {
  EXPECT_EQ(liveKeys(), (std::vector<std::string>{"logging.level", "telemetry.status_period_s"}));
}

}  // namespace
}  // namespace drift::daemon
