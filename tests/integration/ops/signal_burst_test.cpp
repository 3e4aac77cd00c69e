// SIGTERM bursts against real driftd processes: three SIGTERMs within a few milliseconds, at
// start-up (while the main thread is not yet waiting for signals, so the kernel hands a
// process-directed signal to any thread that does not block it) and while running. Every run
// must reach the safe stop and exit 0, whatever threads the linked libraries started before
// main() (signal_guard.hpp). Also: the number of shared libraries driftd loads, and that a
// thread started before main() with the signals unblocked is refused at start-up.
#include <gtest/gtest.h>
#include <unistd.h>

#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tests/integration/ops/ops_support.hpp"

namespace drift::ops_test {
namespace {

constexpr int kRuns = 50;
constexpr int kBatch = 5;  // driftds at once: keeps a 2-core machine from starving them

void burst(pid_t pid) {
  for (int i = 0; i < 3; ++i) {
    ::kill(pid, SIGTERM);
    if (i < 2) ::usleep(3000);  // three signals within ~6 ms
  }
}

TEST(DriftdSignalBurst, EveryBurstEndsInTheSafeStopWithExitZero) {
  int at_startup = 0;
  for (int first = 0; first < kRuns; first += kBatch) {
    std::vector<std::unique_ptr<Daemon>> ds;
    for (int i = first; i < first + kBatch; ++i)
      ds.push_back(std::make_unique<Daemon>("burst" + std::to_string(i)));
    for (int j = 0; j < kBatch; ++j) {
      Daemon& d = *ds[static_cast<size_t>(j)];
      if ((first + j) % 2 == 0) {
        // Start-up: as soon as driftd printed anything (main() runs, configure() is under way
        // or just done); the signals stay pending until the supervisor loop takes them.
        ASSERT_TRUE(waitFor([&] { return !d.log().empty(); }, 60.0)) << "run " << first + j;
        if (d.log().find("\nready") == std::string::npos &&
            d.log().find("driftd: ready") == std::string::npos) {
          ++at_startup;
        }
      } else {
        ASSERT_TRUE(d.waitLog("driftd: ready")) << "run " << first + j << ": " << d.log();
      }
      burst(d.pid());
    }
    for (int j = 0; j < kBatch; ++j) {
      Daemon& d = *ds[static_cast<size_t>(j)];
      const int run = first + j;
      const auto code = d.stop(0, 60.0);  // signal 0: only wait
      ASSERT_TRUE(code.has_value()) << "run " << run << ": driftd did not exit\n" << d.log();
      EXPECT_EQ(*code, 0) << "run " << run << " (128 + 15 = killed by SIGTERM)\n" << d.log();
      const std::string rep = readFile(d.report());
      EXPECT_NE(rep.find("\"safe_stop\":true"), std::string::npos)
          << "run " << run << ": " << rep << "\n"
          << d.log();
      EXPECT_NE(d.log().find("received SIGTERM: stopping safely"), std::string::npos)
          << "run " << run << ": " << d.log();
    }
  }
  // The start-up half is what exercises threads that do not block SIGTERM; make sure some of
  // the bursts really landed before the supervisor loop.
  EXPECT_GT(at_startup, 0);
}

TEST(DriftdLinkage, DriftdLoadsAtMostFortySharedLibraries) {
  const RunResult r = run({"/usr/bin/ldd", driftdPath()});
  ASSERT_EQ(r.code, 0) << r.err;
  // OpenCV (and through it libblas.so.3, whose OpenBLAS pool started threads before main())
  // belongs to drift-vision: driftd links neither.
  EXPECT_EQ(r.out.find("opencv"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("blas"), std::string::npos) << r.out;
  std::istringstream in(r.out);
  std::string line;
  int libs = 0;
  while (std::getline(in, line))
    libs += line.find_first_not_of(" \t") != std::string::npos ? 1 : 0;
  EXPECT_LE(libs, 40) << r.out;
}

// No library of driftd's starts a thread before main() any more, so one that does (here a
// preloaded library) is a start-up error naming the thread, not a logged warning.
TEST(DriftdSignalMasks, AThreadStartedBeforeMainIsAStartUpError) {
  Daemon d("early", {}, {}, {{"LD_PRELOAD", DRIFT_EARLY_THREAD_PRELOAD}});
  const auto code = d.stop(0, 60.0);  // signal 0: only wait
  ASSERT_TRUE(code.has_value()) << "driftd did not exit\n" << d.log();
  EXPECT_EQ(*code, 1) << d.log();
  EXPECT_NE(d.log().find("(early-thread): SIG"), std::string::npos) << d.log();
  EXPECT_NE(d.log().find("refusing to start"), std::string::npos) << d.log();
  EXPECT_EQ(d.log().find("driftd: ready"), std::string::npos) << d.log();
}

// The same driftd without the preloaded library starts (every thread blocks the signals).
TEST(DriftdSignalMasks, EveryThreadBlocksTheSupervisorSignals) {
  Daemon d("masks");
  ASSERT_TRUE(d.waitLog("driftd: ready")) << d.log();
  EXPECT_EQ(d.log().find("unblocked"), std::string::npos) << d.log();
  const auto code = d.stop(SIGTERM, 60.0);
  ASSERT_TRUE(code.has_value()) << d.log();
  EXPECT_EQ(*code, 0) << d.log();
}

}  // namespace
}  // namespace drift::ops_test
