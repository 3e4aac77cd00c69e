// LatestBoard (comms/dds/latest_board.hpp): a writer flat out against a reader.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <thread>

#include "comms/dds/latest_board.hpp"

namespace drift::comms::dds {
namespace {

struct Value {
  uint64_t seq;
  std::array<uint64_t, 40> body;  // all equal to seq: a torn read is detectable
};

TEST(LatestBoardStress, ReaderNeverSeesTornOrOlderValue) {
  LatestBoard<Value> b;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    Value w{};
    for (uint64_t i = 1; i <= 300'000; ++i) {
      w.seq = i;
      w.body.fill(i);
      b.writeFromNonRT(w);
    }
    done.store(true);
  });
  uint64_t last = 0, reads = 0, torn = 0, backwards = 0, last_ver = 0;
  Value v{};
  while (!done.load()) {
    uint64_t ver = 0;
    if (!b.readFromRT(v, ver)) continue;
    ++reads;
    for (uint64_t x : v.body)
      torn += (x != v.seq) ? 1 : 0;
    if (v.seq < last || ver < last_ver) ++backwards;
    EXPECT_EQ(ver, v.seq) << "version counts completed writes";
    last = v.seq;
    last_ver = ver;
  }
  writer.join();
  EXPECT_EQ(torn, 0U);
  EXPECT_EQ(backwards, 0U);
  uint64_t ver = 0;
  ASSERT_TRUE(b.readFromRT(v, ver));
  EXPECT_EQ(v.seq, 300'000U);
  EXPECT_GT(reads, 0U);
}

}  // namespace
}  // namespace drift::comms::dds
