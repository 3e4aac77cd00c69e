#include "comms/can/frame_io.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace drift::comms::can {

const char* toString(IoStatus s) noexcept {
  switch (s) {
    case IoStatus::kOk:
      return "ok";
    case IoStatus::kWouldBlock:
      return "would_block";
    case IoStatus::kNoBuffer:
      return "no_buffer";
    case IoStatus::kDown:
      return "down";
    case IoStatus::kBadFrame:
      return "bad_frame";
    case IoStatus::kError:
      return "error";
  }
  return "?";
}

void toKernel(const Frame& f, struct can_frame& out) noexcept {
  std::memset(&out, 0, sizeof(out));
  out.can_id = f.id;
  out.len = std::min<uint8_t>(f.len, CAN_MAX_DLEN);
  std::copy_n(f.data.begin(), out.len, out.data);
}

void toKernel(const Frame& f, struct canfd_frame& out) noexcept {
  std::memset(&out, 0, sizeof(out));
  out.can_id = f.id;
  out.len = std::min<uint8_t>(f.len, CANFD_MAX_DLEN);
  out.flags = f.flags;
  std::copy_n(f.data.begin(), out.len, out.data);
}

namespace {
IoStatus fromErrno(int e, int* err) noexcept {
  if (err != nullptr) *err = e;
  switch (e) {
    case EAGAIN:
      return IoStatus::kWouldBlock;
    case ENOBUFS:
      return IoStatus::kNoBuffer;
    case ENETDOWN:
    case ENXIO:
    case EPIPE:
    case ECONNRESET:
    case ENOTCONN:
      return IoStatus::kDown;
    default:
      return IoStatus::kError;
  }
}
}  // namespace

IoStatus readFrame(int fd, Frame& out, int* err) noexcept {
  struct canfd_frame buf {};
  ssize_t n;
  do {
    n = ::read(fd, &buf, sizeof(buf));
  } while (n < 0 && errno == EINTR);
  if (n < 0) return fromErrno(errno, err);
  if (n == 0) {  // a stream/seqpacket peer closed; a CAN socket never returns 0
    if (err != nullptr) *err = ECONNRESET;
    return IoStatus::kDown;
  }
  if (static_cast<size_t>(n) == CAN_MTU) {
    out.fd = false;
    out.flags = 0;
    out.len = std::min<uint8_t>(buf.len, CAN_MAX_DLEN);
  } else if (static_cast<size_t>(n) == CANFD_MTU) {
    out.fd = true;
    out.flags = buf.flags;
    out.len = std::min<uint8_t>(buf.len, CANFD_MAX_DLEN);
  } else {
    return IoStatus::kBadFrame;
  }
  out.id = buf.can_id;
  std::copy_n(buf.data, out.len, out.data.begin());
  std::fill(out.data.begin() + out.len, out.data.end(), uint8_t{0});
  return IoStatus::kOk;
}

IoStatus writeFrame(int fd, const Frame& f, int* err) noexcept {
  ssize_t n;
  size_t want;
  if (f.fd) {
    if (!isValidFdLength(f.len)) return IoStatus::kBadFrame;
    struct canfd_frame k {};
    toKernel(f, k);
    want = CANFD_MTU;
    do {
      n = ::write(fd, &k, want);
    } while (n < 0 && errno == EINTR);
  } else {
    if (f.len > CAN_MAX_DLEN) return IoStatus::kBadFrame;
    struct can_frame k {};
    toKernel(f, k);
    want = CAN_MTU;
    do {
      n = ::write(fd, &k, want);
    } while (n < 0 && errno == EINTR);
  }
  if (n < 0) return fromErrno(errno, err);
  if (static_cast<size_t>(n) != want) return IoStatus::kBadFrame;
  return IoStatus::kOk;
}

}  // namespace drift::comms::can
