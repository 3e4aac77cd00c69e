#pragma once
// Deterministic contents for the board tests: every pixel and token is a function of its
// sequence number, so a reader can check that what it got is one complete write. The token
// pattern is replicated in tests/unit/vision/boards/test_drift_vision.py (bit-exact cross-language
// check); change both together.

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "vision/boards/feature_board.hpp"
#include "vision/boards/observation_board.hpp"

namespace drift::vision::test {

inline uint8_t pixelAt(uint32_t cam, uint64_t seq, size_t j) {
  return static_cast<uint8_t>((j * 7 + cam * 31 + seq * 13) & 0xFFU);
}

inline void fillPixels(std::span<uint8_t> px, uint32_t cam, uint64_t seq) {
  for (size_t j = 0; j < px.size(); ++j)
    px[j] = pixelAt(cam, seq, j);
}

// Index of the first pixel that differs from the pattern of `seq`, or -1.
inline long firstBadPixel(std::span<const uint8_t> px, uint32_t cam, uint64_t seq) {
  for (size_t j = 0; j < px.size(); ++j) {
    if (px[j] != pixelAt(cam, seq, j)) return static_cast<long>(j);
  }
  return -1;
}

inline ObservationMeta obsMeta(uint32_t cam, uint64_t seq, uint32_t joints) {
  ObservationMeta m;
  m.capture_ns = static_cast<int64_t>(1000 * seq + cam);
  m.step = static_cast<int64_t>(10 * seq);
  m.state_ns = static_cast<int64_t>(1000 * seq) - 5;
  m.joints = joints;
  for (uint32_t j = 0; j < joints; ++j)
    m.q[j] = static_cast<double>(seq) + 0.25 * j;
  return m;
}

// Finite float32 bit patterns of all kinds (denormals, -0, huge, tiny) as a function of
// (seq, i): an exponent of all ones is folded back into the finite range.
inline uint32_t tokenBits(uint64_t seq, size_t i) {
  uint32_t x =
      static_cast<uint32_t>(i) * 2654435761U + static_cast<uint32_t>(seq) * 40503U + 0x9E3779B9U;
  x ^= x >> 15;
  if (((x >> 23) & 0xFFU) == 0xFFU) x ^= 0x40000000U;
  return x;
}

inline std::vector<float> tokenPattern(uint64_t seq, size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t b = tokenBits(seq, i);
    std::memcpy(&v[i], &b, 4);
  }
  return v;
}

inline bool tokensMatch(const float* got, uint64_t seq, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    uint32_t b;
    std::memcpy(&b, &got[i], 4);
    if (b != tokenBits(seq, i)) return false;
  }
  return true;
}

// A second mapping of a named segment, as another process would have it (malformed-content
// and header tests write through it).
class RawShm {
 public:
  explicit RawShm(const std::string& name) {
    const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
    if (fd < 0) return;
    struct stat st {};
    ::fstat(fd, &st);
    size_ = static_cast<size_t>(st.st_size);
    void* p = ::mmap(nullptr, size_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ::close(fd);
    if (p != MAP_FAILED) base_ = static_cast<char*>(p);
  }
  ~RawShm() {
    if (base_ != nullptr) ::munmap(base_, size_);
  }
  RawShm(const RawShm&) = delete;
  RawShm& operator=(const RawShm&) = delete;
  char* base() const { return base_; }
  template <typename T>
  T* at(size_t off) const {
    return reinterpret_cast<T*>(base_ + off);  // NOLINT
  }

 private:
  char* base_ = nullptr;
  size_t size_ = 0;
};

inline void truncateShm(const std::string& name, size_t bytes) {
  const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
  if (fd >= 0) {
    if (::ftruncate(fd, static_cast<off_t>(bytes)) != 0) { /* checked by the test's open */
    }
    ::close(fd);
  }
}

}  // namespace drift::vision::test
