// rt::LogRing: bounded, never blocks the producer, counts what it drops, delivers in order.
#include "rt/log_ring.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

namespace drift::rt {
namespace {

LogRecord rec(uint64_t tick) {
  LogRecord r;
  r.tick = tick;
  r.a = static_cast<int64_t>(tick) * 3;
  r.event = LogEvent::kUnderrunStart;
  r.level = LogLevel::kWarning;
  return r;
}

TEST(LogRing, FullRingDropsAndCountsInsteadOfBlocking) {
  auto ring = std::make_unique<LogRing>();
  for (uint64_t i = 0; i < LogRing::kCapacity; ++i)
    ASSERT_TRUE(ring->pushFromRT(rec(i)));
  EXPECT_FALSE(ring->pushFromRT(rec(9999)));
  EXPECT_FALSE(ring->pushFromRT(rec(9999)));
  EXPECT_EQ(ring->lost(), 2U);
  LogRecord out;
  for (uint64_t i = 0; i < LogRing::kCapacity; ++i) {
    ASSERT_TRUE(ring->popFromNonRT(out));
    EXPECT_EQ(out.tick, i);
    EXPECT_EQ(out.a, static_cast<int64_t>(i) * 3);
  }
  EXPECT_FALSE(ring->popFromNonRT(out));
  EXPECT_TRUE(ring->pushFromRT(rec(5)));  // space again after draining
}

TEST(LogRing, ConcurrentProducerAndConsumerLoseNothingThatWasAccepted) {
  auto ring = std::make_unique<LogRing>();
  constexpr uint64_t kN = 200'000;
  std::atomic<bool> done{false};  // seq_cst: test code
  std::thread producer([&] {
    for (uint64_t i = 0; i < kN; ++i)
      ring->pushFromRT(rec(i));
    done = true;
  });
  uint64_t received = 0, last = 0;
  bool ordered = true;
  LogRecord out;
  auto take = [&] {
    if (received > 0 && out.tick <= last) ordered = false;
    if (out.a != static_cast<int64_t>(out.tick) * 3) ordered = false;  // a torn record
    last = out.tick;
    ++received;
  };
  while (true) {
    if (ring->popFromNonRT(out)) {
      take();
      continue;
    }
    if (done) {
      while (ring->popFromNonRT(out))
        take();
      break;
    }
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(received + ring->lost(), kN);
  EXPECT_EQ(ring->pushed(), received);
}

TEST(LogRing, FormatsEveryEvent) {
  LogRecord r;
  r.tick = 42;
  r.event = LogEvent::kFaultLatched;
  r.a = static_cast<int64_t>(FaultCode::kEstop);
  r.b = 100;
  EXPECT_NE(formatLogRecord(r).find("fault latched: estop at step 100"), std::string::npos);
  r.event = LogEvent::kLifecycle;
  r.a = static_cast<int64_t>(Lifecycle::kActive);
  r.b = static_cast<int64_t>(Lifecycle::kFault);
  r.c = static_cast<int64_t>(FaultCode::kOverruns);
  EXPECT_NE(formatLogRecord(r).find("lifecycle: active -> fault (fault overruns)"),
            std::string::npos);
  r.event = LogEvent::kLateChunk;
  r.c = 1;
  EXPECT_NE(formatLogRecord(r).find("accepted"), std::string::npos);
  r.c = 0;
  EXPECT_NE(formatLogRecord(r).find("rejected"), std::string::npos);
  for (auto e : {LogEvent::kReset, LogEvent::kUnderrunStart, LogEvent::kSafeStop}) {
    r.event = e;
    EXPECT_NE(formatLogRecord(r).find("(tick 42)"), std::string::npos);
  }
}

}  // namespace
}  // namespace drift::rt
