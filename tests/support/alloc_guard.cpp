// The one allocation counter of the tests (alloc_guard.hpp). Global operator new/delete are
// replaced and the malloc family is interposed, forwarding to glibc's implementation, so
// allocation behaviour is unchanged; each entry point notes the allocation for a
// calling-thread guard (thread_local) and for an any-thread guard (a global atomic).
#include "tests/support/alloc_guard.hpp"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>
#include <vector>

namespace {
thread_local bool t_counting = false;
thread_local std::uint64_t t_allocs = 0;
// relaxed: the counter and its flag synchronise with nothing; the guard's owner reads the
// count after joining (or being handed results by) the threads it counts.
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocs{0};

// Out of line so that a debugger can break on a counted allocation (gdb: b allocationSeen).
__attribute__((noinline)) void allocationSeen() noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
}

void noteAlloc() noexcept {
  if (t_counting) ++t_allocs;
  if (g_counting.load(std::memory_order_relaxed)) allocationSeen();
}
}  // namespace

namespace drift::test {

bool allocCountingAvailable() {
#ifdef DRIFT_SANITIZER_BUILD
  return false;
#else
  return true;
#endif
}

AllocGuard::AllocGuard(AllocScope scope) : scope_(scope) {
  if (scope_ == AllocScope::kCallingThread) {
    t_allocs = 0;
    t_counting = true;
  } else {
    g_allocs.store(0, std::memory_order_relaxed);
    g_counting.store(true, std::memory_order_relaxed);
  }
}

AllocGuard::~AllocGuard() {
  if (scope_ == AllocScope::kCallingThread) {
    t_counting = false;
  } else {
    g_counting.store(false, std::memory_order_relaxed);
  }
}

std::uint64_t AllocGuard::count() const {
  return scope_ == AllocScope::kCallingThread ? t_allocs : g_allocs.load(std::memory_order_relaxed);
}

std::uint64_t countedSelfTestAllocations(AllocScope scope) {
  AllocGuard g(scope);
  // volatile: the compiler may elide an allocation whose result is unused (it knows the
  // semantics of new and malloc), which would leave nothing to count.
  std::vector<int>* volatile v = new std::vector<int>(100);
  void* volatile m = std::malloc(64);
  const std::uint64_t n = g.count();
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
void free(void* p) {
  __libc_free(p);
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
