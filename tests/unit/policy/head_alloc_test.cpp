// A forward pass after warm-up allocates nothing: global operator new/delete are replaced
// in this binary and malloc-family calls (Eigen allocates with malloc, not new) are
// interposed, and both are counted while a flag is set.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "golden_case.hpp"
#include "policy/head/drifov_head.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocs{0};

// Out of line so that a debugger can break on a counted allocation (gdb: b allocationSeen).
__attribute__((noinline)) void allocationSeen() noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
}

void noteAlloc() noexcept {
  if (g_counting.load(std::memory_order_relaxed)) allocationSeen();
}

// Counts allocations made on any thread (the head's workers included) inside its scope.
class AllocationCounter {
 public:
  AllocationCounter() {
    g_allocs.store(0);
    g_counting.store(true);
  }
  ~AllocationCounter() { g_counting.store(false); }
  long count() const { return g_allocs.load(); }
};
}  // namespace

#ifndef DRIFT_SANITIZER_BUILD
// The sanitizers own malloc and new; replacing them there would break their bookkeeping.
extern "C" {
void* __libc_malloc(std::size_t);  // NOLINT: glibc's implementation behind malloc
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  noteAlloc();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  noteAlloc();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  noteAlloc();
  return __libc_realloc(p, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  noteAlloc();
  void* p = __libc_memalign(align, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t align, std::size_t n) {
  noteAlloc();
  return __libc_memalign(align, n);
}
}

void* operator new(std::size_t n) {
  noteAlloc();
  if (void* p = __libc_malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  noteAlloc();
  return __libc_malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
  return operator new(n, t);
}
void* operator new(std::size_t n, std::align_val_t a) {
  noteAlloc();
  if (void* p = __libc_memalign(static_cast<std::size_t>(a), n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return operator new(n, a);
}
// Everything above came from glibc's malloc family, so glibc's free releases it.
void operator delete(void* p) noexcept {
  __libc_free(p);
}
void operator delete[](void* p) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  __libc_free(p);
}
#endif

namespace drift::policy {
namespace {

#ifdef DRIFT_SANITIZER_BUILD
#define SKIP_UNDER_SANITIZERS() GTEST_SKIP() << "allocation counting is off under sanitizers"
#else
#define SKIP_UNDER_SANITIZERS() (void)0
#endif

TEST(HeadAllocations, CounterSeesNewAndMalloc) {
  SKIP_UNDER_SANITIZERS();
  // Guards the guard: the counter must catch both allocation paths.
  AllocationCounter c;
  auto* v = new std::vector<int>(100);
  void* m = std::malloc(64);
  const long n = c.count();
  std::free(m);
  delete v;
  EXPECT_GE(n, 3);
}

class HeadAllocationsThreads : public ::testing::TestWithParam<int> {};

TEST_P(HeadAllocationsThreads, ForwardAfterWarmupAllocatesNothing) {
  SKIP_UNDER_SANITIZERS();
  auto a = test::loadGoldenCase("partial_prefix");
  auto b = test::loadGoldenCase("offset_zero");
  ASSERT_TRUE(a.ok() && b.ok());
  auto head = DrifOvHead::load(test::goldenLoadOptions(a->model_path, a->embodiment, GetParam()));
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

INSTANTIATE_TEST_SUITE_P(Threads, HeadAllocationsThreads, ::testing::Values(1, 2));

}  // namespace
}  // namespace drift::policy
