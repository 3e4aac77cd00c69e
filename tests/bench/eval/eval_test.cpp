// A tiny sweep of drift_eval (seconds): what must hold whatever the tuning.
#include <gtest/gtest.h>

#include "tests/bench/eval/report.hpp"
#include "tests/bench/eval/sweeps.hpp"
#include "tests/support/test_config.hpp"

namespace drift::eval {
namespace {

class EvalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto c = config::loadConfig(test::sourceDir() + "/config/sim.yaml");
    ASSERT_TRUE(c.ok()) << c.error();
    cfg_ = c.value();
    w_.delay.initial_steps = 8;
    w_.scripted_gain = 0.005;
    w_.scripted_damping = 0.15;
    w_.observation_noise = 0.005;
  }
  EpisodeSpec spec(policy::HandoffStrategy s, const std::string& profile) const {
    EpisodeSpec e;
    e.strategy = s;
    e.latency = *findProfile(latencyProfiles(), profile);
    e.seed = 3;
    e.goals = 3;
    e.max_seconds = 8.0;
    return e;
  }
  config::Config cfg_;
  policy::WorkerConfig w_;
};

TEST_F(EvalTest, PrefixCopyHasExactlyZeroSeamsInsideThePrefixAndNoUnderrunsAt3To8Steps) {
  EpisodeResult ex;
  EpisodeSpec sp = spec(policy::HandoffStrategy::kPrefixCopy, "uniform");
  sp.goals = 8;
  sp.max_seconds = 20.0;
  const CellStats c = runCell(cfg_, w_, sp, 3, &ex);
  EXPECT_TRUE(c.errors.empty());
  EXPECT_GE(c.handoffs, 60U);
  EXPECT_GE(c.inside_prefix, c.handoffs * 3 / 4);
  EXPECT_EQ(c.inside_nonzero_pos, 0U);  // bit-identical committed rows
  EXPECT_EQ(c.max_inside_dpos, 0.0);
  EXPECT_GT(c.slope_in_prefix, 0U);
  EXPECT_EQ(c.slope_nonzero, 0U);
  EXPECT_EQ(c.exec_inside_nonzero, 0U);  // the executor's own row seam agrees
  EXPECT_EQ(c.underruns, 0U);
  EXPECT_EQ(c.prefix_mismatch, 0U);
  EXPECT_GE(c.delay.p50, 3.0);
  EXPECT_LE(c.delay.max, 8.0);
  EXPECT_GT(c.goals_mean, 0.0);  // the robot moves and reaches goals
  EXPECT_FALSE(ex.tick_seq.empty());
  EXPECT_FALSE(ex.chunks.empty());
}

TEST_F(EvalTest, ReplaceHasNonZeroSeamsOnAMovingRobot) {
  const CellStats pc =
      runCell(cfg_, w_, spec(policy::HandoffStrategy::kPrefixCopy, "uniform"), 1, nullptr);
  const CellStats rp =
      runCell(cfg_, w_, spec(policy::HandoffStrategy::kReplace, "uniform"), 1, nullptr);
  EXPECT_GE(rp.handoffs, 10U);
  EXPECT_GT(rp.dpos.mean, 0.0);
  EXPECT_GT(rp.dpos.max, 1e-3);  // > 1 mrad somewhere
  EXPECT_GT(rp.dvel.mean, pc.dvel.mean);
  EXPECT_GT(rp.dpos.mean, pc.dpos.mean);
}

TEST_F(EvalTest, SynchronousModeHoldsWhileAsynchronousDoesNot) {
  EpisodeSpec s = spec(policy::HandoffStrategy::kPrefixCopy, "uniform");
  s.exec_horizon = 10;
  s.horizon = 64;
  s.mode = ReplanMode::kSync;
  const CellStats sync = runCell(cfg_, w_, s, 1, nullptr);
  s.mode = ReplanMode::kAsync;
  const CellStats async = runCell(cfg_, w_, s, 1, nullptr);
  EXPECT_GT(sync.hold_s, 0.5);  // >= 3 steps of hold per 10 executed actions
  EXPECT_GT(sync.underruns, 5U);
  EXPECT_EQ(async.hold_s, 0.0);
  EXPECT_EQ(async.underruns, 0U);
  EXPECT_GE(async.goals_mean, sync.goals_mean);
}

TEST_F(EvalTest, EpisodesAreDeterministicForTheirSeed) {
  const EpisodeSpec s = spec(policy::HandoffStrategy::kBlend, "lognormal");
  const EpisodeResult a = runEpisode(cfg_, w_, s);
  const EpisodeResult b = runEpisode(cfg_, w_, s);
  ASSERT_EQ(a.adoptions.size(), b.adoptions.size());
  for (size_t i = 0; i < a.adoptions.size(); ++i) {
    EXPECT_EQ(a.adoptions[i].step, b.adoptions[i].step);
    EXPECT_EQ(a.adoptions[i].dpos, b.adoptions[i].dpos);
  }
  EXPECT_EQ(a.tracking_rms, b.tracking_rms);
  EXPECT_EQ(a.delays, b.delays);
}

TEST(EvalReport, ReplacesOnlyItsOwnSectionOfBenchmarks) {
  const std::string other = "# Benchmarks\n\n## Head\n\nhead numbers\n";
  const std::string mine = std::string(kBenchmarksHeading) + "\n\nv1\n";
  const std::string once = replaceSection(other, mine);
  EXPECT_EQ(once, other + "\n" + mine);
  const std::string tail = "\n## Queue\n\nqueue numbers\n";
  const std::string twice =
      replaceSection(once + tail, std::string(kBenchmarksHeading) + "\n\n### sub\n\nv2\n");
  EXPECT_NE(twice.find("head numbers"), std::string::npos);
  EXPECT_NE(twice.find("queue numbers"), std::string::npos);
  EXPECT_NE(twice.find("v2"), std::string::npos);
  EXPECT_EQ(twice.find("v1"), std::string::npos);
}

}  // namespace
}  // namespace drift::eval
