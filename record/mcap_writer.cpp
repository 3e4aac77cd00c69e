#include "record/mcap_writer.hpp"

#include <zlib.h>
#include <zstd.h>

#include <utility>

#include "record/mcap_format.hpp"

namespace drift::record {

using namespace mcap;

namespace {

uint32_t crcUpdate(uint32_t crc, const std::string& b) {
  return static_cast<uint32_t>(
      crc32(crc, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(b.size())));
}

std::string mapStrStr(const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    putStr(body, k);
    putStr(body, v);
  }
  std::string out;
  put<uint32_t>(out, static_cast<uint32_t>(body.size()));
  return out + body;
}

std::string mapU16U64(const std::map<uint16_t, uint64_t>& m) {
  std::string out;
  put<uint32_t>(out, static_cast<uint32_t>(m.size() * 10));
  for (const auto& [k, v] : m) {
    put<uint16_t>(out, k);
    put<uint64_t>(out, v);
  }
  return out;
}

}  // namespace

Result<McapWriter> McapWriter::open(const std::string& path, const McapOptions& opts) {
  if (opts.compression != "zstd" && !opts.compression.empty()) {
    return makeError("mcap '" + path + "': compression '" + opts.compression +
                     "' is not supported (zstd or none)");
  }
  McapWriter w;
  w.opts_ = opts;
  w.path_ = path;
  w.file_ = std::fopen(path.c_str(), "wb");
  if (w.file_ == nullptr) return errnoError("mcap: cannot create '" + path + "'");
  std::string header;
  putStr(header, opts.profile);
  putStr(header, opts.library);
  if (auto r = w.emit(std::string(kMagic, 8) + record(kHeader, header)); !r)
    return makeError(r.error());
  return w;
}

McapWriter::McapWriter(McapWriter&& o) noexcept {
  *this = std::move(o);
}

McapWriter& McapWriter::operator=(McapWriter&& o) noexcept {
  if (this == &o) return *this;
  if (file_ != nullptr) (void)close();
  file_ = std::exchange(o.file_, nullptr);
  path_ = std::move(o.path_);
  opts_ = std::move(o.opts_);
  offset_ = o.offset_;
  summary_bytes_ = o.summary_bytes_;
  data_crc_ = o.data_crc_;
  schema_records_ = std::move(o.schema_records_);
  channel_records_ = std::move(o.channel_records_);
  next_sequence_ = std::move(o.next_sequence_);
  channel_counts_ = std::move(o.channel_counts_);
  message_count_ = o.message_count_;
  first_time_ = o.first_time_;
  last_time_ = o.last_time_;
  chunk_ = std::move(o.chunk_);
  chunk_start_ = o.chunk_start_;
  chunk_end_ = o.chunk_end_;
  chunk_has_messages_ = o.chunk_has_messages_;
  chunk_msg_index_ = std::move(o.chunk_msg_index_);
  chunk_index_ = std::move(o.chunk_index_);
  attachment_index_ = std::move(o.attachment_index_);
  return *this;
}

McapWriter::~McapWriter() {
  if (file_ != nullptr) (void)close();
}

Result<void> McapWriter::emit(const std::string& bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    return errnoError("mcap: write to '" + path_ + "' failed");
  }
  offset_ += bytes.size();
  data_crc_ = crcUpdate(data_crc_, bytes);
  return {};
}

uint64_t McapWriter::projectedBytes() const {
  uint64_t schemas = 0;
  for (const auto& r : schema_records_)
    schemas += r.size();
  for (const auto& r : channel_records_)
    schemas += r.size();
  // Open chunk: its header (~60) and one MessageIndex per channel (entries of 16 bytes).
  uint64_t open_chunk = chunk_.empty() ? 0 : chunk_.size() + 64;
  for (const auto& [ch, entries] : chunk_msg_index_)
    open_chunk += 15 + 16 * entries.size();
  // DataEnd 13, Statistics ~60 + 10 per channel, five SummaryOffsets 26 each, footer 29, magic 8.
  const uint64_t fixed = 13 + 60 + 10 * channel_records_.size() + 5 * 26 + 29 + 8;
  return offset_ + open_chunk + summary_bytes_ + schemas + fixed;
}

Result<uint16_t> McapWriter::addSchema(const std::string& name, const std::string& encoding,
                                       const std::string& data) {
  const auto id = static_cast<uint16_t>(schema_records_.size() + 1);
  std::string c;
  put<uint16_t>(c, id);
  putStr(c, name);
  putStr(c, encoding);
  putStr(c, data);
  schema_records_.push_back(record(kSchema, c));
  if (auto r = emit(schema_records_.back()); !r) return makeError(r.error());
  return id;
}

Result<uint16_t> McapWriter::addChannel(uint16_t schema_id, const std::string& topic,
                                        const std::string& message_encoding,
                                        const std::map<std::string, std::string>& metadata) {
  const auto id = static_cast<uint16_t>(channel_records_.size() + 1);
  std::string c;
  put<uint16_t>(c, id);
  put<uint16_t>(c, schema_id);
  putStr(c, topic);
  putStr(c, message_encoding);
  c += mapStrStr(metadata);
  channel_records_.push_back(record(kChannel, c));
  channel_counts_[id] = 0;
  if (auto r = emit(channel_records_.back()); !r) return makeError(r.error());
  return id;
}

Result<void> McapWriter::addAttachment(const std::string& name, const std::string& media_type,
                                       const std::string& data, uint64_t log_time) {
  if (auto r = flushChunk(); !r) return r;
  std::string c;
  put<uint64_t>(c, log_time);
  put<uint64_t>(c, 0);  // create_time: not available
  putStr(c, name);
  putStr(c, media_type);
  put<uint64_t>(c, data.size());
  c += data;
  put<uint32_t>(c, crcUpdate(0, c));  // CRC of the preceding fields
  const std::string rec = record(kAttachment, c);
  attachment_index_.push_back({offset_, rec.size(), log_time, data.size(), name, media_type});
  summary_bytes_ += 9 + 40 + 8 + name.size() + media_type.size();
  return emit(rec);
}

Result<void> McapWriter::write(uint16_t channel, uint64_t log_time, uint64_t publish_time,
                               std::span<const uint8_t> data) {
  if (file_ == nullptr) return makeError("mcap '" + path_ + "': write after close");
  if (channel == 0 || channel > channel_records_.size()) {
    return makeError("mcap '" + path_ + "': unknown channel " + std::to_string(channel));
  }
  std::string c;
  put<uint16_t>(c, channel);
  put<uint32_t>(c, next_sequence_[channel]++);
  put<uint64_t>(c, log_time);
  put<uint64_t>(c, publish_time);
  c.append(reinterpret_cast<const char*>(data.data()), data.size());
  chunk_msg_index_[channel].emplace_back(log_time, chunk_.size());
  chunk_ += record(kMessage, c);
  if (!chunk_has_messages_ || log_time < chunk_start_) chunk_start_ = log_time;
  if (!chunk_has_messages_ || log_time > chunk_end_) chunk_end_ = log_time;
  if (message_count_ == 0 || log_time < first_time_) first_time_ = log_time;
  if (message_count_ == 0 || log_time > last_time_) last_time_ = log_time;
  chunk_has_messages_ = true;
  ++message_count_;
  ++channel_counts_[channel];
  if (chunk_.size() >= opts_.chunk_bytes) return flushChunk();
  return {};
}

Result<void> McapWriter::flushChunk() {
  if (chunk_.empty()) return {};
  std::string payload;
  if (opts_.compression == "zstd") {
    payload.resize(ZSTD_compressBound(chunk_.size()));
    const size_t n = ZSTD_compress(payload.data(), payload.size(), chunk_.data(), chunk_.size(),
                                   opts_.zstd_level);
    if (ZSTD_isError(n) != 0) {
      return makeError("mcap '" + path_ + "': zstd: " + ZSTD_getErrorName(n));
    }
    payload.resize(n);
  } else {
    payload = chunk_;
  }
  std::string c;
  put<uint64_t>(c, chunk_start_);
  put<uint64_t>(c, chunk_end_);
  put<uint64_t>(c, chunk_.size());
  put<uint32_t>(c, crcUpdate(0, chunk_));
  putStr(c, opts_.compression);
  put<uint64_t>(c, payload.size());
  c += payload;
  const std::string rec = record(kChunk, c);
  ChunkIndexEntry e{chunk_start_,   chunk_end_,    offset_, rec.size(), 0,
                    payload.size(), chunk_.size(), {}};
  if (auto r = emit(rec); !r) return r;
  // One MessageIndex per channel with messages in the chunk (std::map: ascending channel id).
  const uint64_t index_start = offset_;
  for (const auto& [ch, entries] : chunk_msg_index_) {
    std::string m;
    put<uint16_t>(m, ch);
    put<uint32_t>(m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      put<uint64_t>(m, t);
      put<uint64_t>(m, off);
    }
    e.index_offsets[ch] = offset_;
    if (auto r = emit(record(kMessageIndex, m)); !r) return r;
  }
  e.index_length = offset_ - index_start;
  // The ChunkIndex record close() writes for this chunk (its fixed fields, the map, the name).
  summary_bytes_ += 9 + 48 + 4 + 10 * e.index_offsets.size() + 4 + opts_.compression.size() + 16;
  chunk_index_.push_back(std::move(e));
  chunk_.clear();
  chunk_msg_index_.clear();
  chunk_has_messages_ = false;
  return {};
}

Result<void> McapWriter::close() {
  if (file_ == nullptr) return {};
  Result<void> res = flushChunk();
  if (res) {
    std::string de;
    put<uint32_t>(de, data_crc_);
    res = emit(record(kDataEnd, de));
  }
  if (res) {
    // Summary: one group per opcode, each located by a SummaryOffset record.
    const uint64_t summary_start = offset_;
    std::vector<std::pair<uint8_t, std::string>> groups;
    std::string g;
    for (const auto& s : schema_records_)
      g += s;
    groups.emplace_back(kSchema, std::move(g));
    g.clear();
    for (const auto& s : channel_records_)
      g += s;
    groups.emplace_back(kChannel, std::move(g));
    std::string st;
    put<uint64_t>(st, message_count_);
    put<uint16_t>(st, static_cast<uint16_t>(schema_records_.size()));
    put<uint32_t>(st, static_cast<uint32_t>(channel_records_.size()));
    put<uint32_t>(st, static_cast<uint32_t>(attachment_index_.size()));
    put<uint32_t>(st, 0);  // metadata records
    put<uint32_t>(st, static_cast<uint32_t>(chunk_index_.size()));
    put<uint64_t>(st, message_count_ == 0 ? 0 : first_time_);
    put<uint64_t>(st, message_count_ == 0 ? 0 : last_time_);
    st += mapU16U64(channel_counts_);
    groups.emplace_back(kStatistics, record(kStatistics, st));
    g.clear();
    for (const auto& e : chunk_index_) {
      std::string c;
      put<uint64_t>(c, e.start_time);
      put<uint64_t>(c, e.end_time);
      put<uint64_t>(c, e.offset);
      put<uint64_t>(c, e.length);
      c += mapU16U64(e.index_offsets);
      put<uint64_t>(c, e.index_length);
      putStr(c, opts_.compression);
      put<uint64_t>(c, e.compressed);
      put<uint64_t>(c, e.uncompressed);
      g += record(kChunkIndex, c);
    }
    groups.emplace_back(kChunkIndex, std::move(g));
    g.clear();
    for (const auto& a : attachment_index_) {
      std::string c;
      put<uint64_t>(c, a.offset);
      put<uint64_t>(c, a.length);
      put<uint64_t>(c, a.log_time);
      put<uint64_t>(c, 0);  // create_time
      put<uint64_t>(c, a.data_size);
      putStr(c, a.name);
      putStr(c, a.media_type);
      g += record(kAttachmentIndex, c);
    }
    groups.emplace_back(kAttachmentIndex, std::move(g));
    std::string offsets;
    for (auto& [op, bytes] : groups) {
      if (bytes.empty()) continue;
      std::string so;
      put<uint8_t>(so, op);
      put<uint64_t>(so, offset_);
      put<uint64_t>(so, bytes.size());
      offsets += record(kSummaryOffset, so);
      if (res) res = emit(bytes);
    }
    const uint64_t offsets_start = offset_;
    if (res) res = emit(offsets);
    // The summary CRC covers the summary and offset sections and the footer up to its own field.
    std::string footer;
    put<uint8_t>(footer, kFooter);
    put<uint64_t>(footer, 20);
    put<uint64_t>(footer, summary_start);
    put<uint64_t>(footer, offsets_start);
    if (res) {
      // Re-read nothing: the CRC of [summary_start, here) is recomputed from the groups.
      uint32_t crc = 0;
      for (const auto& [op, bytes] : groups)
        crc = crcUpdate(crc, bytes);
      crc = crcUpdate(crc, offsets);
      crc = crcUpdate(crc, footer);
      put<uint32_t>(footer, crc);
      res = emit(footer + std::string(kMagic, 8));
    }
  }
  if (std::fclose(file_) != 0 && res) res = errnoError("mcap: closing '" + path_ + "' failed");
  file_ = nullptr;
  return res;
}

}  // namespace drift::record
