// A forward pass after warm-up allocates nothing, on the calling thread or the head's workers
// (tests/support/alloc_guard.hpp in its any-thread scope counts new/delete and the malloc
// family on every thread).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>
#include <tuple>

#include "tests/support/alloc_guard.hpp"

#include "golden_case.hpp"
#include "policy/head/drifov_head.hpp"

struct AllocationCounter : drift::test::AllocGuard {
  AllocationCounter() : AllocGuard(drift::test::AllocScope::kAnyThread) {}
};

namespace drift::policy {
namespace {

TEST(HeadAllocations, CounterSeesNewAndMalloc) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  EXPECT_GE(drift::test::countedSelfTestAllocations(drift::test::AllocScope::kAnyThread),
            3U);  // the counter catches new and malloc
}

class HeadAllocationsThreads : public ::testing::TestWithParam<std::tuple<int, WeightType>> {};

TEST_P(HeadAllocationsThreads, ForwardAfterWarmupAllocatesNothing) {
  DRIFT_SKIP_UNDER_SANITIZERS();
  auto a = test::loadGoldenCase("partial_prefix");
  auto b = test::loadGoldenCase("offset_zero");
  ASSERT_TRUE(a.ok() && b.ok());
  auto opts = test::goldenLoadOptions(a->model_path, a->embodiment, std::get<0>(GetParam()));
  opts.dtype = std::get<1>(GetParam());
  auto head = DrifOvHead::load(opts);
  ASSERT_TRUE(head.ok()) << head.error();
  std::vector<float> out(a->expected.size());
  ASSERT_EQ(head->predict(a->request(1), out), HeadStatus::kOk);  // warm-up
  ASSERT_EQ(head->predict(b->request(2), out), HeadStatus::kOk);

  long with_new_features = 0, with_cached_features = 0, rejected = 0;
  {
    AllocationCounter c;
    (void)head->predict(a->request(3), out);  // new feature frame: recomputes K/V
    with_new_features = c.count();
  }
  {
    AllocationCounter c;
    for (int i = 0; i < 3; ++i)
      (void)head->predict(b->request(3), out);  // cached K/V
    with_cached_features = c.count();
  }
  {
    AllocationCounter c;
    HeadRequest r = a->request(3);
    r.offset = r.prefix_len + 1;
    (void)head->predict(r, out);
    rejected = c.count();
  }
  EXPECT_EQ(with_new_features, 0);
  EXPECT_EQ(with_cached_features, 0);
  EXPECT_EQ(rejected, 0);
}

INSTANTIATE_TEST_SUITE_P(Threads, HeadAllocationsThreads,
                         ::testing::Combine(::testing::Values(1, 2),
                                            ::testing::Values(WeightType::kF32, WeightType::kBf16)),
                         [](const auto& p) {
                           return "t" + std::to_string(std::get<0>(p.param)) + "_" +
                                  weightTypeName(std::get<1>(p.param));
                         });

}  // namespace
}  // namespace drift::policy
