#include "comms/dds/latest_board.hpp"

#include <gtest/gtest.h>

#include <array>

namespace drift::comms::dds {
namespace {

struct Value {
  uint64_t seq;
  std::array<uint64_t, 40> body;  // all equal to seq: a torn read is detectable
};

TEST(LatestBoard, EmptyThenNewestValueWithVersion) {
  LatestBoard<Value> b;
  Value v{};
  uint64_t ver = 0;
  EXPECT_FALSE(b.readFromRT(v, ver));
  EXPECT_EQ(b.version(), 0U);
  for (uint64_t i = 1; i <= 3; ++i) {
    Value w{};
    w.seq = i;
    w.body.fill(i);
    b.writeFromNonRT(w);
  }
  ASSERT_TRUE(b.readFromRT(v, ver));
  EXPECT_EQ(v.seq, 3U);
  EXPECT_EQ(ver, 3U);
  EXPECT_EQ(b.version(), 3U);
}

}  // namespace
}  // namespace drift::comms::dds
