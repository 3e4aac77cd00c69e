#include "config/features.hpp"

#include "config/section_parsers.hpp"

namespace drift::config {

const char* toString(FeatureSourceKind k) {
  switch (k) {
    case FeatureSourceKind::kSim:
      return "sim";
    case FeatureSourceKind::kBuiltin:
      return "builtin";
    case FeatureSourceKind::kShm:
      return "shm";
    case FeatureSourceKind::kDds:
      return "dds";
    case FeatureSourceKind::kMujoco:
      return "mujoco";
  }
  return "?";
}

namespace {

bool validShmName(const std::string& n) {
  return n.size() >= 2 && n.size() < 200 && n[0] == '/' && n.find('/', 1) == std::string::npos;
}

}  // namespace

FeatureSourceConfig parseFeatures(YamlNode n, const Config& cfg, bool has_cameras) {
  FeatureSourceConfig f;
  f.observation_board = cfg.queue.shm_name + ".obs";
  f.feature_board = cfg.queue.shm_name + ".feat";
  f.dds.robot = cfg.robot.name;
  if (n.isNull()) return f;
  {
    if (!n.isMap()) n.fail("must be a map");
    const auto src = n.getEnumOr("source", {"sim", "builtin", "shm", "dds", "mujoco"}, "sim");
    f.kind = src == "sim"       ? FeatureSourceKind::kSim
             : src == "builtin" ? FeatureSourceKind::kBuiltin
             : src == "shm"     ? FeatureSourceKind::kShm
             : src == "mujoco"  ? FeatureSourceKind::kMujoco
                                : FeatureSourceKind::kDds;
    if (f.kind == FeatureSourceKind::kMujoco && cfg.hal.type != "mujoco") {
      n.child("source").fail(
          "'mujoco' encodes the MuJoCo scene's ground truth (docs/mujoco_features.md): it needs "
          "hal.type mujoco, not '" +
          cfg.hal.type + "'");
    }
    if (f.encodedInProcess()) {
      f.image_tokens = n.getOr<int>("image_tokens", f.image_tokens);
      f.text_tokens = n.getOr<int>("text_tokens", f.text_tokens);
      require(f.image_tokens >= 1 && f.text_tokens >= 0 && f.image_tokens + f.text_tokens <= 512, n,
              "image_tokens >= 1, text_tokens >= 0, at most 512 in all");
      n.finish();
      return f;
    }
    if (!has_cameras) {
      n.fail("policy.features.source '" + src +
             "' needs cameras: the daemon owns the cameras and pairs their frames with the "
             "robot state (see docs/cameras.md)");
    }
    f.instruction = n.getOr<std::string>("instruction", "");
    require(f.instruction.size() < 256, n.childOr("instruction"),
            "at most 255 bytes (the observation board's instruction field)");
    f.max_observation_age_s = n.getOr<double>("max_observation_age_s", f.max_observation_age_s);
    require(f.max_observation_age_s > 0 && f.max_observation_age_s <= 10,
            n.childOr("max_observation_age_s"), "must be in (0, 10] seconds");
    f.max_tokens = n.getOr<uint32_t>("max_tokens", f.max_tokens);
    require(f.max_tokens >= 1 && f.max_tokens <= 4096, n.childOr("max_tokens"),
            "must be in [1, 4096]");
    f.observation_board = n.getOr<std::string>("observation_board", f.observation_board);
    require(validShmName(f.observation_board), n.childOr("observation_board"),
            "a POSIX shm name: '/' then up to 198 characters without '/'");
    f.feature_board = n.getOr<std::string>("feature_board", f.feature_board);
    require(validShmName(f.feature_board), n.childOr("feature_board"),
            "a POSIX shm name: '/' then up to 198 characters without '/'");
    require(f.feature_board != f.observation_board && f.feature_board != cfg.queue.shm_name,
            n.childOr("feature_board"),
            "must differ from the observation board and queue.shm_name");
    YamlNode b = n.childOr("builtin");
    if (f.kind == FeatureSourceKind::kBuiltin) {
      require(!b.isNull(), n, "source 'builtin' needs a builtin section (weights)");
      f.encoder_weights = cfg.resolvePath(b.get<std::string>("weights"));
      f.encoder_threads = b.getOr<int>("threads", 1);
      require(f.encoder_threads >= 1 && f.encoder_threads <= 16, b.childOr("threads"),
              "must be in [1, 16]");
      f.encoder_rate_hz = b.getOr<double>("rate_hz", f.encoder_rate_hz);
      require(f.encoder_rate_hz > 0 && f.encoder_rate_hz <= 1000, b.childOr("rate_hz"),
              "must be in (0, 1000]");
      b.finish();
    } else if (!b.isNull()) {
      b.fail("a builtin section is only read with source 'builtin'");
    }
    YamlNode d = n.childOr("dds");
    if (f.kind == FeatureSourceKind::kDds) {
      if (!d.isNull()) {
        f.dds.domain = d.getOr<uint32_t>("domain", 0);
        require(f.dds.domain <= 230, d.childOr("domain"), "must be in [0, 230]");
        const auto xml = d.getOr<std::string>("cyclonedds_config", "");
        f.dds.cyclonedds_config = xml.empty() ? xml : cfg.resolvePath(xml);
        f.dds.check_robot = d.getOr<bool>("check_robot", true);
        f.dds.topic_prefix = d.getOr<std::string>("topic_prefix", f.dds.topic_prefix);
        require(!f.dds.topic_prefix.empty(), d.childOr("topic_prefix"), "must not be empty");
        f.dds.robot = d.getOr<std::string>("robot", f.dds.robot);
        d.finish();
      }
    } else if (!d.isNull()) {
      d.fail("a dds section is only read with source 'dds'");
    }
    n.finish();
  }
  return f;
}

}  // namespace drift::config
