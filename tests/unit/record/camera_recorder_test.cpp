// CameraRecorder against a real observation board in shm (written by this test as a camera
// would): every new frame becomes one foxglove.CompressedImage message whose base64 JPEG decodes
// (libjpeg) to the board's pixels; frames the camera replaced before a poll are counted as
// dropped, frames left out by max_fps as skipped; the board may appear after the recorder.
#include "record/camera_recorder.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

// clang-format off
#include <cstdio>
#include <jpeglib.h>
// clang-format on

#include <cstring>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "record/mcap_reader.hpp"
#include "tests/support/test_config.hpp"

namespace drift::record {
namespace {

namespace fs = std::filesystem;

std::vector<uint8_t> base64Decode(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    const int v = val(c);
    if (v < 0) break;  // '=' padding
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<uint8_t>((acc >> bits) & 0xFFU));
    }
  }
  return out;
}

// Decodes with libjpeg (a JPEG that is not one fails the test through libjpeg's exit).
std::vector<uint8_t> decodeJpeg(const std::vector<uint8_t>& jpeg, uint32_t& w, uint32_t& h) {
  jpeg_decompress_struct d{};
  jpeg_error_mgr err{};
  d.err = jpeg_std_error(&err);
  jpeg_create_decompress(&d);
  jpeg_mem_src(&d, jpeg.data(), jpeg.size());
  jpeg_read_header(&d, TRUE);
  d.out_color_space = JCS_RGB;
  jpeg_start_decompress(&d);
  w = d.output_width;
  h = d.output_height;
  std::vector<uint8_t> px(static_cast<size_t>(w) * h * 3);
  while (d.output_scanline < d.output_height) {
    JSAMPROW row = px.data() + static_cast<size_t>(d.output_scanline) * w * 3;
    jpeg_read_scanlines(&d, &row, 1);
  }
  jpeg_finish_decompress(&d);
  jpeg_destroy_decompress(&d);
  return px;
}

TEST(Base64, Rfc4648Vectors) {
  const std::pair<const char*, const char*> v[] = {
      {"", ""},        {"f", "Zg=="},        {"fo", "Zm8="},
      {"foo", "Zm9v"}, {"foob", "Zm9vYg=="}, {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, want] : v) {
    std::string out;
    base64Encode(reinterpret_cast<const uint8_t*>(in), std::strlen(in), out);
    EXPECT_EQ(out, want) << in;
  }
}

class CameraRecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = test::uniqueShmName("camrec");
    path_ = (fs::temp_directory_path() / ("drift-camrec-" + std::to_string(::getpid()) + ".mcap"))
                .string();
  }
  void TearDown() override {
    board_.reset();
    std::error_code ec;
    fs::remove(path_, ec);
  }
  void createBoard() {
    vision::ObservationBoardSpec spec;
    spec.cameras = {"front", "wrist"};
    spec.width = 32;
    spec.height = 24;
    spec.joints = 2;
    auto b = vision::ObservationBoard::create(name_, spec);
    ASSERT_TRUE(b.ok()) << b.error();
    board_.emplace(std::move(b.value()));
  }
  // A frame of one colour per camera and frame (so a JPEG of it decodes to nearly that colour).
  void commit(uint32_t cam, int64_t capture_ns, uint8_t shade) {
    auto px = board_->beginWrite(cam);
    for (size_t i = 0; i < px.size(); i += 3) {
      px[i] = shade;
      px[i + 1] = static_cast<uint8_t>(255 - shade);
      px[i + 2] = static_cast<uint8_t>(cam * 100);
    }
    vision::ObservationMeta m;
    m.capture_ns = capture_ns;
    m.step = capture_ns / 20'000'000;
    m.state_ns = capture_ns - 1000;
    m.joints = 2;
    m.q[0] = 0.25;
    m.q[1] = -0.5;
    ASSERT_NE(board_->commitWrite(cam, m), 0U);
  }

  std::string name_, path_;
  std::optional<vision::ObservationBoard> board_;
};

TEST_F(CameraRecorderTest, FramesRoundTripAndLossesAreCounted) {
  config::RecordingConfig rc;
  rc.jpeg_quality = 95;
  rc.cameras_max_fps = 20.0;  // 50 ms between frames written
  CameraRecorder cr(name_, rc);
  auto w = McapWriter::open(path_, McapOptions{});
  ASSERT_TRUE(w.ok()) << w.error();
  cr.beginEpisode();
  // No board yet (a MuJoCo HAL creates it later): nothing written, nothing counted.
  ASSERT_TRUE(cr.poll(*w, 0).ok());
  createBoard();
  commit(0, 1'000'000'000, 10);
  // The open is retried at most every 200 ms.
  ASSERT_TRUE(cr.poll(*w, 100'000'000).ok());
  EXPECT_EQ(cr.counters().frames, 0U);
  ASSERT_TRUE(cr.poll(*w, 300'000'000).ok());
  EXPECT_EQ(cr.counters().frames, 1U);
  ASSERT_TRUE(cr.poll(*w, 300'000'000).ok());  // the same frame again: not written twice
  EXPECT_EQ(cr.counters().frames, 1U);
  // Three frames of camera 0 before the next poll: the first two are lost, the third written.
  commit(0, 1'060'000'000, 60);
  commit(0, 1'120'000'000, 120);
  commit(0, 1'180'000'000, 180);
  commit(1, 1'010'000'000, 40);
  ASSERT_TRUE(cr.poll(*w, 400'000'000).ok());
  EXPECT_EQ(cr.counters().frames, 3U);
  EXPECT_EQ(cr.counters().dropped, 2U);
  // 30 ms after the last one written: left out by max_fps.
  commit(0, 1'210'000'000, 210);
  ASSERT_TRUE(cr.poll(*w, 500'000'000).ok());
  EXPECT_EQ(cr.counters().frames, 3U);
  EXPECT_EQ(cr.counters().skipped, 1U);
  ASSERT_TRUE(w->close().ok());

  std::map<std::string, std::vector<nlohmann::json>> got;
  auto c = readMcap(path_, [&](const McapMessageView& m) {
    got[m.channel->topic].push_back(nlohmann::json::parse(m.data));
    // The log time is the capture stamp.
    EXPECT_EQ(static_cast<int64_t>(m.log_time),
              got[m.channel->topic].back().at("capture_ns").get<int64_t>());
  });
  ASSERT_TRUE(c.ok()) << c.error();
  ASSERT_EQ(got["/drift/camera/front"].size(), 2U);
  ASSERT_EQ(got["/drift/camera/wrist"].size(), 1U);
  const nlohmann::json& f = got["/drift/camera/front"][1];
  EXPECT_EQ(f.at("frame_seq").get<uint64_t>(), 4U);
  EXPECT_EQ(f.at("capture_ns").get<int64_t>(), 1'180'000'000);
  EXPECT_EQ(f.at("timestamp").at("sec").get<int64_t>(), 1);
  EXPECT_EQ(f.at("timestamp").at("nsec").get<int64_t>(), 180'000'000);
  EXPECT_EQ(f.at("step").get<int64_t>(), 59);
  EXPECT_EQ(f.at("state_ns").get<int64_t>(), 1'180'000'000 - 1000);
  EXPECT_EQ(f.at("q"), nlohmann::json::parse("[0.25, -0.5]"));
  EXPECT_EQ(f.at("format"), "jpeg");
  EXPECT_EQ(f.at("frame_id"), "front");
  EXPECT_EQ(f.at("width").get<uint32_t>(), 32U);
  EXPECT_EQ(f.at("height").get<uint32_t>(), 24U);
  uint32_t w0 = 0, h0 = 0;
  const std::vector<uint8_t> px = decodeJpeg(base64Decode(f.at("data")), w0, h0);
  ASSERT_EQ(w0, 32U);
  ASSERT_EQ(h0, 24U);
  // A flat colour at quality 95: within a few levels of the board's pixels (chroma
  // subsampling and the DCT's rounding).
  for (size_t i = 0; i < px.size(); i += 3) {
    ASSERT_NEAR(px[i], 180, 4) << i;
    ASSERT_NEAR(px[i + 1], 75, 4) << i;
    ASSERT_NEAR(px[i + 2], 0, 4) << i;
  }
  EXPECT_EQ(c->channels.size(), 2U);
}

}  // namespace
}  // namespace drift::record
