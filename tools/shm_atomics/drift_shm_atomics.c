/* drift_shm_atomics: the atomic operations a chunk-queue writer needs, for languages that have
 * none on shared memory (Python's mmap only does plain loads and stores). Load it with ctypes
 * (tools/drift_shm.py does) and pass addresses inside the mapped segment; every address must be
 * naturally aligned (every atomic field of the layout is). See docs/queue.md, "Writing from
 * Python". All operations are sequentially consistent unless the name says otherwise. */
#include <stdatomic.h>
#include <stdint.h>
#include <time.h>

#define DRIFT_API __attribute__((visibility("default")))

DRIFT_API uint64_t drift_load_u64(const void* p) {
  return atomic_load((const _Atomic uint64_t*)p);
}
DRIFT_API void drift_store_u64(void* p, uint64_t v) {
  atomic_store((_Atomic uint64_t*)p, v);
}
DRIFT_API uint32_t drift_load_u32(const void* p) {
  return atomic_load((const _Atomic uint32_t*)p);
}
DRIFT_API void drift_store_u32(void* p, uint32_t v) {
  atomic_store((_Atomic uint32_t*)p, v);
}
/* Release store (the slot's even generation). */
DRIFT_API void drift_store_release_u64(void* p, uint64_t v) {
  atomic_store_explicit((_Atomic uint64_t*)p, v, memory_order_release);
}
/* Returns 1 and stores `desired` if *p == expected; else returns 0 (nothing stored). */
DRIFT_API int drift_cas_u64(void* p, uint64_t expected, uint64_t desired) {
  return atomic_compare_exchange_strong((_Atomic uint64_t*)p, &expected, desired) ? 1 : 0;
}
/* Returns the value before the addition. */
DRIFT_API uint64_t drift_fetch_add_u64(void* p, uint64_t v) {
  return atomic_fetch_add((_Atomic uint64_t*)p, v);
}
DRIFT_API void drift_fence_release(void) {
  atomic_thread_fence(memory_order_release);
}
DRIFT_API void drift_fence_acquire(void) {
  atomic_thread_fence(memory_order_acquire);
}
/* CLOCK_MONOTONIC in ns: the clock of writer_heartbeat_ns. */
DRIFT_API int64_t drift_monotonic_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}
