// Allocation counting on every thread, for the tests whose code under test runs on worker
// threads (the head's and the encoder's intra-op pools): global operator new/delete are
// replaced and the malloc family (Eigen allocates with malloc, not new) is interposed, both
// counting while a counter is alive. Compiled into each such test binary (not a library, so
// the replacements are always linked). tests/support/alloc_counter.hpp counts the calling
// thread only. Off under sanitizers (they interpose the allocator themselves).
#include "tests/support/any_thread_alloc.hpp"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>
#include <vector>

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
}  // namespace

namespace drift::test {

AnyThreadAllocCounter::AnyThreadAllocCounter() {
  g_allocs.store(0);
  g_counting.store(true);
}
AnyThreadAllocCounter::~AnyThreadAllocCounter() {
  g_counting.store(false);
}
long AnyThreadAllocCounter::count() const {
  return g_allocs.load();
}

long countedSelfTestAllocations() {
  AnyThreadAllocCounter c;
  // volatile: the compiler may elide an allocation whose result is unused (it knows the
  // semantics of new and malloc), which would leave nothing to count.
  std::vector<int>* volatile v = new std::vector<int>(100);
  void* volatile m = std::malloc(64);
  const long n = c.count();
  std::free(m);
  delete v;
  return n;
}

}  // namespace drift::test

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
