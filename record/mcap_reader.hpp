#pragma once
// McapReader: reads a whole MCAP file written by McapWriter (or any writer using zstd or no
// chunk compression) front to back: every record of the data section, chunks decompressed and
// their CRC32 checked, the data section CRC checked against DataEnd. What driftd --replay and
// the tests use; independent readers (@mcap/core in the tests) check the files too.
//
// Non-RT: reads the file into memory.

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>

#include "base/result.hpp"

namespace drift::record {

struct McapChannelInfo {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
};

struct McapMessageView {
  const McapChannelInfo* channel = nullptr;
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  std::string_view data;
};

struct McapContents {
  std::map<uint16_t, McapChannelInfo> channels;
  std::map<std::string, std::string> attachments;  // name -> data
  uint64_t messages = 0;
  uint64_t chunks = 0;
};

// Calls `on_message` for every message in file order. Errors name the file and the offset.
Result<McapContents> readMcap(const std::string& path,
                              const std::function<void(const McapMessageView&)>& on_message);

}  // namespace drift::record
