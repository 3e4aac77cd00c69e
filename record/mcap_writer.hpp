#pragma once
// McapWriter: writes MCAP files (https://mcap.dev/spec, major version 0) — the ROS 2 bag and
// Foxglove log format — with this project's own code: leading magic, Header, Schema and Channel
// records, Messages batched into Chunks (zstd or uncompressed, CRC32 of the uncompressed
// records), one MessageIndex per channel after each chunk, Attachments, DataEnd with the data
// section's CRC32, a summary section (Schema, Channel, Statistics, ChunkIndex, AttachmentIndex),
// SummaryOffset records, the Footer with the summary CRC32 and the trailing magic.
//
// Thread contract: one thread at a time. Non-RT: allocates, compresses and writes files.

#include <cstdint>
#include <cstdio>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "base/result.hpp"

namespace drift::record {

struct McapOptions {
  std::string compression = "zstd";  // "zstd" | "" (uncompressed)
  size_t chunk_bytes = 1 << 20;      // uncompressed records per chunk before it is flushed
  int zstd_level = 3;
  std::string profile;  // the Header's profile ("" = none of the well-known ones)
  std::string library = "drift-rt record/mcap_writer";
};

class McapWriter {
 public:
  // Creates (truncates) `path` and writes the magic and the Header.
  static Result<McapWriter> open(const std::string& path, const McapOptions& opts);
  McapWriter(McapWriter&& o) noexcept;
  McapWriter& operator=(McapWriter&& o) noexcept;
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;
  ~McapWriter();  // closes (finishes the file) if still open

  // Returns the new schema id (1, 2, ...). Written to the data section at once.
  Result<uint16_t> addSchema(const std::string& name, const std::string& encoding,
                             const std::string& data);
  // Returns the new channel id (1, 2, ...). schema_id 0 = no schema.
  Result<uint16_t> addChannel(uint16_t schema_id, const std::string& topic,
                              const std::string& message_encoding,
                              const std::map<std::string, std::string>& metadata = {});
  // Outside any chunk (the spec forbids attachments in chunks): the open chunk is flushed first.
  Result<void> addAttachment(const std::string& name, const std::string& media_type,
                             const std::string& data, uint64_t log_time);
  // A message on `channel`; its sequence number counts the channel's messages from 0.
  Result<void> write(uint16_t channel, uint64_t log_time, uint64_t publish_time,
                     std::span<const uint8_t> data);
  Result<void> write(uint16_t channel, uint64_t log_time, const std::string& data) {
    return write(channel, log_time, log_time,
                 {reinterpret_cast<const uint8_t*>(data.data()), data.size()});
  }
  // Flushes the open chunk, writes DataEnd, the summary, the footer and the magic; closes.
  Result<void> close();

  bool isOpen() const { return file_ != nullptr; }
  const std::string& path() const { return path_; }
  // Bytes in the file so far plus the open chunk's uncompressed records (an upper bound of
  // what the file will hold once the chunk is flushed, bar the summary).
  uint64_t bytesSoFar() const { return offset_ + chunk_.size(); }
  // bytesSoFar() plus what close() will still add for what is written so far (the chunk and
  // message indexes of the open chunk, the summary, the footer): the size of the file if it
  // were closed now, to within a few bytes per channel.
  uint64_t projectedBytes() const;
  uint64_t messageCount() const { return message_count_; }
  uint32_t chunkCount() const { return static_cast<uint32_t>(chunk_index_.size()); }

 private:
  McapWriter() = default;
  struct ChunkIndexEntry {
    uint64_t start_time, end_time, offset, length, index_length, compressed, uncompressed;
    std::map<uint16_t, uint64_t> index_offsets;
  };
  struct AttachmentIndexEntry {
    uint64_t offset, length, log_time, data_size;
    std::string name, media_type;
  };
  Result<void> emit(const std::string& bytes);  // to the file, updating offset_ and the CRCs
  Result<void> flushChunk();

  std::FILE* file_ = nullptr;
  std::string path_;
  McapOptions opts_;
  uint64_t offset_ = 0;         // bytes written to the file
  uint64_t summary_bytes_ = 0;  // ChunkIndex + AttachmentIndex records close() will write
  uint32_t data_crc_ =
      0;  // running CRC32 of every byte written (the data section's, until DataEnd)
  std::vector<std::string> schema_records_;   // serialized, for the summary
  std::vector<std::string> channel_records_;  // serialized, for the summary
  std::map<uint16_t, uint32_t> next_sequence_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0;
  uint64_t first_time_ = 0, last_time_ = 0;
  // The open chunk: its uncompressed records and, per channel, (log_time, offset in it).
  std::string chunk_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_msg_index_;
  std::vector<ChunkIndexEntry> chunk_index_;
  std::vector<AttachmentIndexEntry> attachment_index_;
};

}  // namespace drift::record
