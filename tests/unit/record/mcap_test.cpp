// McapWriter -> McapReader round trips, and the reader's CRC checks on damaged files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"

namespace drift::record {
namespace {

std::string tmpPath(const std::string& tag) {
  return "/tmp/drift-mcap-test-" + std::to_string(::getpid()) + "-" + tag + ".mcap";
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Msg {
  std::string topic;
  uint32_t seq;
  uint64_t t;
  std::string data;
};

// 3000 messages on two channels with 4 KiB chunks: many chunks, each with two message indexes.
void writeSample(const std::string& path, const std::string& compression) {
  McapOptions o;
  o.compression = compression;
  o.chunk_bytes = 4096;
  auto w = McapWriter::open(path, o);
  ASSERT_TRUE(w.ok()) << w.error();
  auto s = w->addSchema("drift.Test", "jsonschema", R"({"type":"object"})");
  ASSERT_TRUE(s.ok());
  auto a = w->addChannel(s.value(), "/a", "json");
  auto b = w->addChannel(s.value(), "/b", "json", {{"k", "v"}});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE(w->addAttachment("config.yaml", "application/yaml", "robot: {}\n", 5).ok());
  for (int i = 0; i < 3000; ++i) {
    const std::string d = "{\"i\":" + std::to_string(i) + "}";
    ASSERT_TRUE(w->write(i % 3 == 0 ? b.value() : a.value(), 1000 + i, d).ok());
  }
  EXPECT_EQ(w->messageCount(), 3000U);
  ASSERT_TRUE(w->close().ok());
}

TEST(Mcap, RoundTripZstdAndUncompressed) {
  for (const std::string comp : {"zstd", ""}) {
    const std::string path = tmpPath("rt" + comp);
    writeSample(path, comp);
    std::vector<Msg> got;
    auto c = readMcap(path, [&](const McapMessageView& m) {
      got.push_back({m.channel->topic, m.sequence, m.log_time, std::string(m.data)});
    });
    ASSERT_TRUE(c.ok()) << c.error();
    ASSERT_EQ(got.size(), 3000U);
    EXPECT_GT(c->chunks, 10U);  // 3000 * ~35 bytes in 4 KiB chunks
    uint32_t seq_a = 0, seq_b = 0;
    for (int i = 0; i < 3000; ++i) {
      const bool on_b = i % 3 == 0;
      EXPECT_EQ(got[i].topic, on_b ? "/b" : "/a");
      EXPECT_EQ(got[i].seq, on_b ? seq_b++ : seq_a++);  // per-channel sequence numbers
      EXPECT_EQ(got[i].t, 1000U + i);
      EXPECT_EQ(got[i].data, "{\"i\":" + std::to_string(i) + "}");
    }
    EXPECT_EQ(c->attachments.at("config.yaml"), "robot: {}\n");
    const std::string bytes = slurp(path);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89MCAP0\r\n", 8));
    EXPECT_EQ(bytes.substr(bytes.size() - 8), std::string("\x89MCAP0\r\n", 8));
    std::remove(path.c_str());
  }
}

// A flipped bit inside an (uncompressed) chunk fails its CRC; one in the attachment fails the
// attachment's; a truncated file has no trailing magic.
TEST(Mcap, DamageIsDetected) {
  const std::string path = tmpPath("damage");
  writeSample(path, "");
  const std::string good = slurp(path);
  auto damaged = [&](size_t at) {
    std::string b = good;
    b[at] = static_cast<char>(b[at] ^ 0x10);
    std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
    return readMcap(path, [](const McapMessageView&) {});
  };
  const size_t msg = good.find("{\"i\":1500}");
  ASSERT_NE(msg, std::string::npos);
  auto r = damaged(msg + 5);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("chunk CRC mismatch"), std::string::npos) << r.error();
  const size_t att = good.find("robot: {}");
  r = damaged(att + 1);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("attachment CRC mismatch"), std::string::npos) << r.error();
  std::ofstream(path, std::ios::binary | std::ios::trunc) << good.substr(0, good.size() / 2);
  r = readMcap(path, [](const McapMessageView&) {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("magic"), std::string::npos) << r.error();
  std::remove(path.c_str());
}

TEST(Mcap, UnknownCompressionIsRefused) {
  McapOptions o;
  o.compression = "lz5";
  auto w = McapWriter::open(tmpPath("lz5"), o);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("compression 'lz5'"), std::string::npos);
}

}  // namespace
}  // namespace drift::record
