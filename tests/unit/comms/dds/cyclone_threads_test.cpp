// Cyclone's own threads: the XML fragment, how it combines with the user's config, and what a
// real domain then runs (read from /proc/self/task, the kernel's view of each thread).

#include "comms/dds/cyclone_threads.hpp"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/types.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "comms/dds/participant.hpp"
#include "tests/support/proc_threads.hpp"

namespace drift::comms::dds {
namespace {

namespace fs = std::filesystem;

TEST(DdsCycloneThreads, FragmentNamesEachThreadRealtime) {
  EXPECT_EQ(cycloneThreadsXml({}), "");
  EXPECT_EQ(cycloneThreadsXml({{"recv", 78}, {"gc", 1}}),
            "<CycloneDDS><Domain Id=\"any\"><Threads>"
            "<Thread Name=\"recv\"><Scheduling><Class>realtime</Class><Priority>78</Priority>"
            "</Scheduling></Thread>"
            "<Thread Name=\"gc\"><Scheduling><Class>realtime</Class><Priority>1</Priority>"
            "</Scheduling></Thread>"
            "</Threads></Domain></CycloneDDS>");
}

TEST(DdsCycloneThreads, UserSourcesComeFirst) {
  EXPECT_EQ(domainConfigString("file:///a.xml", "<X/>"), "file:///a.xml,<X/>");
  EXPECT_EQ(domainConfigString("", "<X/>"), "<X/>");
  EXPECT_EQ(domainConfigString("file:///a.xml", ""), "file:///a.xml");
}

TEST(DdsCycloneThreads, ProbeRefusesAnImpossiblePriority) {
  const std::string why = fifoRefusal(100);  // outside SCHED_FIFO's 1..99 for everyone
  EXPECT_NE(why.find("SCHED_FIFO 100 refused"), std::string::npos) << why;
}

// The scheduling of one of this process's threads by name (the first of that name).
drift::test::TaskSched own(const std::multimap<std::string, drift::test::TaskSched>& t,
                           const std::string& name) {
  return t.find(name)->second;
}

// The fragment applies to the threads the user's XML leaves alone; a thread the user's XML
// configures keeps the user's settings (here `tev` asked for timeshare).
TEST(DdsCycloneThreads, DomainThreadsFollowFragmentUnlessTheUserSetThem) {
  if (const std::string why = fifoRefusal(7); !why.empty()) {
    GTEST_SKIP() << "this process may not create SCHED_FIFO threads (" << why
                 << "): run as root to check Cyclone's thread scheduling";
  }
  const fs::path xml =
      fs::temp_directory_path() / ("drift-cyclone-threads-" + std::to_string(getpid()) + ".xml");
  {
    std::ifstream in(DRIFT_DDS_LOOPBACK_XML);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const std::string user_threads =
        "<Threads><Thread Name=\"tev\"><Scheduling><Class>timeshare</Class></Scheduling>"
        "</Thread></Threads>\n  </Domain>";
    text.replace(text.find("</Domain>"), 9, user_threads);
    std::ofstream(xml) << text;
  }
  {
    auto p = Participant::create(ParticipantConfig{211, xml.string()},
                                 {{"recv", 7}, {"tev", 7}, {"dq.builtins", 6}, {"gc", 1}});
    ASSERT_TRUE(p.ok()) << p.error();
    const auto threads = drift::test::threadsOf(getpid());
    ASSERT_TRUE(threads.count("recv") && threads.count("tev") && threads.count("gc") &&
                threads.count("dq.builtins"))
        << "Cyclone 0.10 names its threads recv, tev, gc, dq.builtins";
    EXPECT_EQ(own(threads, "recv").policy, SCHED_FIFO);
    EXPECT_EQ(own(threads, "recv").priority, 7);
    EXPECT_EQ(own(threads, "dq.builtins").policy, SCHED_FIFO);
    EXPECT_EQ(own(threads, "dq.builtins").priority, 6);
    EXPECT_EQ(own(threads, "gc").policy, SCHED_FIFO);
    EXPECT_EQ(own(threads, "gc").priority, 1);
    EXPECT_EQ(own(threads, "tev").policy, SCHED_OTHER) << "the user's XML set tev to timeshare";
    // The thread not listed at all (lease) inherits the creating thread's normal scheduling.
    if (threads.count("lease") > 0) {
      EXPECT_EQ(own(threads, "lease").policy, SCHED_OTHER);
    }
  }
  fs::remove(xml);
}

}  // namespace
}  // namespace drift::comms::dds
