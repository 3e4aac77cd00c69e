#include "config/cameras.hpp"

#include <algorithm>
#include <cctype>

#include "config/section_parsers.hpp"

namespace drift::config {

const char* toString(CameraSourceType t) {
  switch (t) {
    case CameraSourceType::kV4l2:
      return "v4l2";
    case CameraSourceType::kFile:
      return "file";
    case CameraSourceType::kGstreamer:
      return "gstreamer";
    case CameraSourceType::kRtsp:
      return "rtsp";
    case CameraSourceType::kPattern:
      return "pattern";
  }
  return "?";
}

const char* toString(ResizeMode m) {
  switch (m) {
    case ResizeMode::kLetterbox:
      return "letterbox";
    case ResizeMode::kCrop:
      return "crop";
    case ResizeMode::kStretch:
      return "stretch";
  }
  return "?";
}

namespace {

bool startsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// The last element of a gst-launch style pipeline must be an appsink (OpenCV reads from it).
bool endsInAppsink(const std::string& pipeline) {
  const auto bang = pipeline.rfind('!');
  const std::string last = trim(bang == std::string::npos ? pipeline : pipeline.substr(bang + 1));
  return startsWith(last, "appsink");
}

void parseSource(YamlNode n, const Config& cfg, CameraSourceConfig& s) {
  const auto type = n.getEnum("type", {"v4l2", "file", "gstreamer", "rtsp", "pattern"});
  if (type == "v4l2") {
    s.type = CameraSourceType::kV4l2;
    s.device = n.get<std::string>("device");
    require(!s.device.empty(), n.child("device"), "must not be empty (e.g. /dev/video0)");
  } else if (type == "file") {
    s.type = CameraSourceType::kFile;
    const auto p = n.get<std::string>("path");
    require(!p.empty(), n.child("path"), "must not be empty");
    s.path = cfg.resolvePath(p);
    s.loop = n.getOr<bool>("loop", true);
  } else if (type == "gstreamer") {
    s.type = CameraSourceType::kGstreamer;
    s.pipeline = n.get<std::string>("pipeline");
    require(endsInAppsink(s.pipeline), n.child("pipeline"),
            "a GStreamer pipeline for OpenCV must end in an appsink element ('... ! appsink')");
  } else if (type == "rtsp") {
    s.type = CameraSourceType::kRtsp;
    s.url = n.get<std::string>("url");
    require(startsWith(s.url, "rtsp://") || startsWith(s.url, "rtsps://"), n.child("url"),
            "expected an rtsp:// or rtsps:// URL");
  } else {
    s.type = CameraSourceType::kPattern;
  }
  n.finish();
}

std::array<float, 3> parseTriple(YamlNode& n, const std::string& key, std::array<float, 3> v,
                                 bool positive) {
  YamlNode c = n.childOr(key);
  if (c.isNull()) return v;
  const auto vals = c.as<std::vector<double>>();
  require(vals.size() == 3, c, "expected 3 values (one per channel, in output channel order)");
  for (size_t i = 0; i < 3; ++i) {
    require(!positive || vals[i] > 0, c, "values must be > 0");
    v[i] = static_cast<float>(vals[i]);
  }
  return v;
}

void parsePreprocess(YamlNode n, CameraPreprocessConfig& p) {
  if (n.isNull()) return;
  p.width = n.getOr<int>("width", p.width);
  require(p.width >= 1 && p.width <= 4096, n.childOr("width"), "must be in [1, 4096]");
  p.height = n.getOr<int>("height", p.height);
  require(p.height >= 1 && p.height <= 4096, n.childOr("height"), "must be in [1, 4096]");
  const auto mode = n.getEnumOr("resize", {"letterbox", "crop", "stretch"}, "letterbox");
  p.resize = mode == "letterbox" ? ResizeMode::kLetterbox
             : mode == "crop"    ? ResizeMode::kCrop
                                 : ResizeMode::kStretch;
  const int pad = n.getOr<int>("pad_value", p.pad_value);
  require(pad >= 0 && pad <= 255, n.childOr("pad_value"), "must be in [0, 255]");
  p.pad_value = static_cast<uint8_t>(pad);
  p.rgb = n.getOr<bool>("rgb", p.rgb);
  p.mean = parseTriple(n, "mean", p.mean, false);
  p.std = parseTriple(n, "std", p.std, true);
  n.finish();
}

void parseReopen(YamlNode n, CameraReopenConfig& r) {
  if (n.isNull()) return;
  r.initial_backoff_s = n.getOr<double>("initial_backoff_s", r.initial_backoff_s);
  require(r.initial_backoff_s > 0 && r.initial_backoff_s <= 60, n.childOr("initial_backoff_s"),
          "must be in (0, 60]");
  r.max_backoff_s =
      n.getOr<double>("max_backoff_s", std::max(r.max_backoff_s, r.initial_backoff_s));
  require(r.max_backoff_s >= r.initial_backoff_s && r.max_backoff_s <= 3600,
          n.childOr("max_backoff_s"), "must be >= initial_backoff_s and <= 3600");
  n.finish();
}

bool validName(const std::string& name) {
  return !name.empty() && name.size() <= kMaxCameraNameLength &&
         std::all_of(name.begin(), name.end(), [](char c) {
           return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-' ||
                  c == '.';
         });
}

CameraConfig parseCamera(YamlNode n, const Config& cfg) {
  CameraConfig c;
  c.name = n.get<std::string>("name");
  require(validName(c.name), n.child("name"),
          "a camera name is 1 to " + std::to_string(kMaxCameraNameLength) +
              " characters of [A-Za-z0-9_.-]");
  parseSource(n.child("source"), cfg, c.source);
  c.width = n.getOr<int>("width", 0);
  require(c.width >= 0 && c.width <= 8192, n.childOr("width"), "must be in [0, 8192]");
  c.height = n.getOr<int>("height", 0);
  require(c.height >= 0 && c.height <= 8192, n.childOr("height"), "must be in [0, 8192]");
  if ((c.width == 0) != (c.height == 0)) {
    (c.width == 0 ? n.childOr("height") : n.childOr("width"))
        .fail("set both width and height, or neither");
  }
  c.fps = n.getOr<double>("fps", 0.0);
  require(c.fps >= 0 && c.fps <= 1000, n.childOr("fps"), "must be in [0, 1000] (0 = source rate)");
  c.pixel_format = n.getOr<std::string>("pixel_format", "");
  if (!c.pixel_format.empty()) {
    YamlNode pf = n.child("pixel_format");
    require(c.source.type == CameraSourceType::kV4l2, pf,
            "pixel_format applies to v4l2 sources only");
    require(c.pixel_format.size() == 4 &&
                std::all_of(c.pixel_format.begin(), c.pixel_format.end(),
                            [](char ch) { return std::isprint(static_cast<unsigned char>(ch)); }),
            pf, "expected a four-character code such as MJPG or YUYV");
  }
  if (c.source.type == CameraSourceType::kPattern) {
    if (c.width == 0) {
      c.width = 640;
      c.height = 480;
    }
    if (c.fps == 0.0) c.fps = 30.0;
  }
  parsePreprocess(n.childOr("preprocess"), c.preprocess);
  parseReopen(n.childOr("reopen"), c.reopen);
  c.max_staleness_s = n.getOr<double>("max_staleness_s", c.max_staleness_s);
  require(c.max_staleness_s > 0 && c.max_staleness_s <= 60, n.childOr("max_staleness_s"),
          "must be in (0, 60]");
  n.finish();
  return c;
}

}  // namespace

std::vector<CameraConfig> parseCameras(YamlNode list, const Config& cfg) {
  std::vector<CameraConfig> out;
  if (list.isNull()) return out;
  const auto elems = list.elements();
  require(elems.size() <= kMaxCameras, list,
          "at most " + std::to_string(kMaxCameras) + " cameras (got " +
              std::to_string(elems.size()) + ")");
  for (size_t i = 0; i < elems.size(); ++i) {
    CameraConfig c = parseCamera(elems[i], cfg);
    for (size_t j = 0; j < out.size(); ++j) {
      if (out[j].name == c.name) {
        YamlNode e = elems[i];
        e.child("name").fail("camera name '" + c.name + "' is already used by " + list.path() +
                             "[" + std::to_string(j) + "]");
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace drift::config
