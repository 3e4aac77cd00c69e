// LD_PRELOADed into driftd by ops_signal_burst_test: its constructor runs before driftd's own
// (the loader runs every shared library's first) and starts a thread named "early-thread" with
// nothing blocked, as OpenBLAS's pool once did. driftd must refuse to start and name it.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>

namespace {

// release by the thread once its mask is final; acquire by the constructor, which waits for it:
// glibc starts a new thread with every signal blocked and installs the inherited mask only when
// the thread first runs, so without the wait a loaded machine may let driftd check the masks
// before this thread ran (and see it blocked).
std::atomic<bool> g_started{false};

void* sleepForever(void* /*arg*/) {
  // Unblocked explicitly: the point is a thread that leaves them open, whatever mask the
  // process was started with.
  sigset_t s;
  ::sigemptyset(&s);
  ::sigaddset(&s, SIGINT);
  ::sigaddset(&s, SIGTERM);
  ::sigaddset(&s, SIGHUP);
  ::pthread_sigmask(SIG_UNBLOCK, &s, nullptr);
  g_started.store(true, std::memory_order_release);
  for (;;)
    ::pause();
  return nullptr;
}

__attribute__((constructor)) void startEarlyThread() {
  pthread_t t{};
  if (::pthread_create(&t, nullptr, sleepForever, nullptr) == 0) {
    ::pthread_setname_np(t, "early-thread");
    ::pthread_detach(t);
    while (!g_started.load(std::memory_order_acquire))
      ::usleep(1000);
  }
}

}  // namespace
