#include "record/mcap_reader.hpp"

#include <zlib.h>
#include <zstd.h>

#include <fstream>
#include <sstream>
#include <utility>

#include "record/mcap_format.hpp"

namespace drift::record {

using namespace mcap;

namespace {

class Cursor {
 public:
  Cursor(std::string_view b, std::string what) : b_(b), what_(std::move(what)) {}
  bool has(size_t n) const { return at_ + n <= b_.size(); }
  template <typename T>
  T num() {
    need(sizeof(T));
    T v = get<T>(b_, at_);
    at_ += sizeof(T);
    return v;
  }
  std::string_view bytes(uint64_t n) {
    need(n);
    std::string_view v = b_.substr(at_, n);
    at_ += n;
    return v;
  }
  std::string str() { return std::string(bytes(num<uint32_t>())); }
  size_t at() const { return at_; }
  bool done() const { return at_ >= b_.size(); }

 private:
  void need(uint64_t n) const {
    if (at_ + n > b_.size()) throw std::runtime_error(what_ + ": truncated record");
  }
  std::string_view b_;
  std::string what_;
  size_t at_ = 0;
};

struct State {
  McapContents out;
  const std::function<void(const McapMessageView&)>* cb;
  std::string path;
};

void handleRecord(State& s, uint8_t op, std::string_view content, bool in_chunk);

void readRecords(State& s, std::string_view b, bool in_chunk, size_t base, bool* data_end,
                 size_t* data_end_at) {
  Cursor c(b, s.path);
  while (!c.done()) {
    const size_t rec_at = c.at();
    const auto op = c.num<uint8_t>();
    const auto len = c.num<uint64_t>();
    const std::string_view content = c.bytes(len);
    if (!in_chunk && op == kDataEnd) {
      *data_end = true;
      *data_end_at = base + rec_at;
      return;
    }
    handleRecord(s, op, content, in_chunk);
  }
}

void handleRecord(State& s, uint8_t op, std::string_view content, bool in_chunk) {
  Cursor c(content, s.path);
  switch (op) {
    case kChannel: {
      McapChannelInfo ch;
      ch.id = c.num<uint16_t>();
      ch.schema_id = c.num<uint16_t>();
      ch.topic = c.str();
      ch.message_encoding = c.str();
      s.out.channels[ch.id] = ch;
      break;
    }
    case kMessage: {
      McapMessageView m;
      const auto ch = c.num<uint16_t>();
      const auto it = s.out.channels.find(ch);
      if (it == s.out.channels.end()) {
        throw std::runtime_error(s.path + ": message on unknown channel " + std::to_string(ch));
      }
      m.channel = &it->second;
      m.sequence = c.num<uint32_t>();
      m.log_time = c.num<uint64_t>();
      (void)c.num<uint64_t>();
      m.data = content.substr(c.at());
      ++s.out.messages;
      (*s.cb)(m);
      break;
    }
    case kChunk: {
      if (in_chunk) throw std::runtime_error(s.path + ": chunk inside a chunk");
      (void)c.num<uint64_t>();
      (void)c.num<uint64_t>();
      const auto usize = c.num<uint64_t>();
      const auto ucrc = c.num<uint32_t>();
      const std::string comp = c.str();
      const std::string_view payload = c.bytes(c.num<uint64_t>());
      std::string raw;
      if (comp == "zstd") {
        raw.resize(usize);
        const size_t n = ZSTD_decompress(raw.data(), raw.size(), payload.data(), payload.size());
        if (ZSTD_isError(n) != 0 || n != usize) {
          throw std::runtime_error(s.path + ": chunk does not decompress to its size");
        }
      } else if (comp.empty()) {
        raw = std::string(payload);
      } else {
        throw std::runtime_error(s.path + ": unsupported chunk compression '" + comp + "'");
      }
      const auto crc = static_cast<uint32_t>(
          crc32(0, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size())));
      if (ucrc != 0 && crc != ucrc) throw std::runtime_error(s.path + ": chunk CRC mismatch");
      ++s.out.chunks;
      bool end = false;
      size_t end_at = 0;
      readRecords(s, raw, true, 0, &end, &end_at);
      break;
    }
    case kAttachment: {
      (void)c.num<uint64_t>();
      (void)c.num<uint64_t>();
      const std::string name = c.str();
      (void)c.str();
      const std::string_view data = c.bytes(c.num<uint64_t>());
      const size_t crc_at = c.at();
      const auto want = c.num<uint32_t>();
      const auto crc = static_cast<uint32_t>(
          crc32(0, reinterpret_cast<const Bytef*>(content.data()), static_cast<uInt>(crc_at)));
      if (want != 0 && crc != want) throw std::runtime_error(s.path + ": attachment CRC mismatch");
      s.out.attachments[name] = std::string(data);
      break;
    }
    default:
      break;  // schemas, indexes and unknown records carry nothing replay needs
  }
}

}  // namespace

Result<McapContents> readMcap(const std::string& path,
                              const std::function<void(const McapMessageView&)>& on_message) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return errnoError("mcap: cannot open '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string b = ss.str();
  if (b.size() < 16 || b.compare(0, 8, std::string(kMagic, 8)) != 0 ||
      b.compare(b.size() - 8, 8, std::string(kMagic, 8)) != 0) {
    return makeError("mcap '" + path + "': not an MCAP file (magic missing; truncated?)");
  }
  State s{{}, &on_message, "mcap '" + path + "'"};
  try {
    bool end = false;
    size_t end_at = 0;
    readRecords(s, std::string_view(b).substr(8, b.size() - 16), false, 8, &end, &end_at);
    if (!end) return makeError(s.path + ": no DataEnd record (the file was not closed)");
    const auto want = get<uint32_t>(b, end_at + 9);
    const auto crc = static_cast<uint32_t>(
        crc32(0, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(end_at)));
    if (want != 0 && crc != want) return makeError(s.path + ": data section CRC mismatch");
  } catch (const std::exception& e) {
    return makeError(e.what());
  }
  return s.out;
}

}  // namespace drift::record
