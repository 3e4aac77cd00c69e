#include "comms/can/frame.hpp"

#include <algorithm>
#include <cstring>

namespace drift::comms::can {

namespace {

constexpr char kHex[] = "0123456789ABCDEF";

// Appends into a fixed buffer; remembers overflow instead of writing past the end.
struct Out {
  char* p;
  size_t cap;
  size_t n = 0;
  bool overflow = false;
  void put(char c) noexcept {
    if (n + 1 >= cap) {
      overflow = true;
      return;
    }
    p[n++] = c;
  }
  void hex(uint32_t v, int digits) noexcept {
    for (int i = digits - 1; i >= 0; --i)
      put(kHex[(v >> (4 * i)) & 0xFU]);
  }
  void dec(uint64_t v, int min_digits) noexcept {
    char tmp[24];
    int k = 0;
    do {
      tmp[k++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0 && k < 24);
    while (k < min_digits && k < 24)
      tmp[k++] = '0';
    while (k > 0)
      put(tmp[--k]);
  }
  void str(std::string_view s) noexcept {
    for (char c : s)
      put(c);
  }
};

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

Frame makeFrame(uint32_t sff_id, std::initializer_list<uint8_t> bytes) noexcept {
  Frame f;
  f.id = sff_id & CAN_SFF_MASK;
  f.len = static_cast<uint8_t>(std::min<size_t>(bytes.size(), CAN_MAX_DLEN));
  std::copy_n(bytes.begin(), f.len, f.data.begin());
  return f;
}

bool isValidFdLength(uint8_t len) noexcept {
  if (len <= 8) return true;
  switch (len) {
    case 12:
    case 16:
    case 20:
    case 24:
    case 32:
    case 48:
    case 64:
      return true;
    default:
      return false;
  }
}

bool operator==(const Frame& a, const Frame& b) noexcept {
  return a.id == b.id && a.len == b.len && a.fd == b.fd && a.flags == b.flags &&
         std::equal(a.data.begin(), a.data.begin() + a.len, b.data.begin());
}

size_t formatCandump(char* out, size_t cap, int64_t stamp_ns, std::string_view iface,
                     const Frame& f) noexcept {
  if (cap == 0) return 0;
  Out o{out, cap};
  const uint64_t ns = stamp_ns < 0 ? 0 : static_cast<uint64_t>(stamp_ns);
  o.put('(');
  o.dec(ns / 1'000'000'000ULL, 1);
  o.put('.');
  o.dec((ns % 1'000'000'000ULL) / 1000ULL, 6);
  o.put(')');
  o.put(' ');
  o.str(iface);
  o.put(' ');
  // candump prints error frames and extended ids with 8 digits (flags for error frames kept).
  if (f.isError()) {
    o.hex(f.id & (CAN_ERR_MASK | CAN_ERR_FLAG), 8);
  } else if (f.isExtended()) {
    o.hex(f.id & CAN_EFF_MASK, 8);
  } else {
    o.hex(f.id & CAN_SFF_MASK, 3);
  }
  o.put('#');
  if (f.fd) {
    o.put('#');
    o.hex(f.flags & 0xFU, 1);
  } else if (f.isRemote()) {
    o.put('R');
  }
  if (!f.isRemote() || f.fd) {
    for (uint8_t i = 0; i < f.len && i < f.data.size(); ++i)
      o.hex(f.data[i], 2);
  }
  if (o.overflow) {
    out[0] = '\0';
    return 0;
  }
  out[o.n] = '\0';
  return o.n;
}

std::string formatCandump(int64_t stamp_ns, std::string_view iface, const Frame& f) {
  std::string s(40 + iface.size() + 2 * CANFD_MAX_DLEN, '\0');
  const size_t n = formatCandump(s.data(), s.size(), stamp_ns, iface, f);
  s.resize(n);
  return s;
}

std::optional<LoggedFrame> parseCandump(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r'))
    line.remove_suffix(1);
  if (line.size() < 4 || line[0] != '(') return std::nullopt;
  const size_t close = line.find(')');
  const size_t dot = line.find('.');
  if (close == std::string_view::npos || dot == std::string_view::npos || dot > close) {
    return std::nullopt;
  }
  LoggedFrame lf;
  int64_t sec = 0;
  for (size_t i = 1; i < dot; ++i) {
    if (line[i] < '0' || line[i] > '9') return std::nullopt;
    sec = sec * 10 + (line[i] - '0');
  }
  int64_t usec = 0;
  for (size_t i = dot + 1; i < close; ++i) {
    if (line[i] < '0' || line[i] > '9') return std::nullopt;
    usec = usec * 10 + (line[i] - '0');
  }
  lf.stamp_ns = sec * 1'000'000'000LL + usec * 1000LL;
  std::string_view rest = line.substr(close + 1);
  if (rest.empty() || rest[0] != ' ') return std::nullopt;
  rest.remove_prefix(1);
  const size_t sp = rest.find(' ');
  if (sp == std::string_view::npos || sp == 0) return std::nullopt;
  lf.iface = std::string(rest.substr(0, sp));
  rest.remove_prefix(sp + 1);
  const size_t hash = rest.find('#');
  if (hash == std::string_view::npos || (hash != 3 && hash != 8)) return std::nullopt;
  uint32_t id = 0;
  for (size_t i = 0; i < hash; ++i) {
    const int v = hexValue(rest[i]);
    if (v < 0) return std::nullopt;
    id = (id << 4) | static_cast<uint32_t>(v);
  }
  Frame& f = lf.frame;
  if (hash == 8 && (id & CAN_ERR_FLAG) == 0) id |= CAN_EFF_FLAG;
  f.id = id;
  rest.remove_prefix(hash + 1);
  if (!rest.empty() && rest[0] == '#') {
    if (rest.size() < 2 || hexValue(rest[1]) < 0) return std::nullopt;
    f.fd = true;
    f.flags = static_cast<uint8_t>(hexValue(rest[1]));
    rest.remove_prefix(2);
  } else if (!rest.empty() && rest[0] == 'R') {
    f.id |= CAN_RTR_FLAG;
    return lf;
  }
  if (rest.size() % 2 != 0 || rest.size() / 2 > (f.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) {
    return std::nullopt;
  }
  f.len = static_cast<uint8_t>(rest.size() / 2);
  for (uint8_t i = 0; i < f.len; ++i) {
    const int hi = hexValue(rest[2 * i]);
    const int lo = hexValue(rest[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    f.data[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  return lf;
}

}  // namespace drift::comms::can
