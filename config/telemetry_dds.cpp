#include "config/telemetry_dds.hpp"

#include <cmath>

#include "config/section_parsers.hpp"

namespace drift::config {

int64_t DdsTelemetryConfig::periodNs() const {
  return static_cast<int64_t>(std::llround(1e9 / rate_hz));
}

namespace {

// A DDS topic name as ROS 2 maps it ("rt/" + the ROS name): letters, digits, '_' and '/'
// separators, no empty segment.
bool validTopicName(const std::string& s) {
  if (s.empty() || s.front() == '/' || s.back() == '/') return false;
  char prev = '/';
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '/';
    if (!ok || (c == '/' && prev == '/')) return false;
    prev = c;
  }
  return true;
}

// `key: true` (the default name), `key: false` (not published) or `key: <topic name>`.
std::string parseTopic(YamlNode& topics, const std::string& key, const std::string& fallback,
                       const std::string& default_name) {
  if (!topics.has(key)) {
    topics.skip(key);
    return fallback;
  }
  YamlNode t = topics.child(key);
  if (!t.isScalar()) t.fail("expected true, false or a topic name");
  std::string v = t.raw().Scalar();
  if (v == "false") return "";
  if (v == "true") return default_name;
  require(validTopicName(v), t,
          "'" + v + "' is not a topic name (letters, digits, '_' and '/' separators)");
  return v;
}

}  // namespace

DdsTelemetryConfig parseDdsTelemetry(YamlNode n, const Config& cfg) {
  if (!n.isMap()) n.fail("must be a map");
  DdsTelemetryConfig c;
  c.participant.domain_id = n.getOr<uint32_t>("domain_id", 0);
  require(c.participant.domain_id <= 230, n.childOr("domain_id"), "must be in [0, 230]");
  c.participant.config_file = cfg.resolvePath(n.getOr<std::string>("cyclonedds_config", ""));
  c.rate_hz = n.getOr<double>("rate_hz", c.rate_hz);
  require(std::isfinite(c.rate_hz) && c.rate_hz > 0.0 && c.rate_hz <= 1000.0, n.childOr("rate_hz"),
          "must be in (0, 1000]");
  c.frame_id = n.getOr<std::string>("frame_id", cfg.robot.name);
  c.hardware_id = n.getOr<std::string>("hardware_id", cfg.robot.name);

  YamlNode topics = n.childOr("topics");
  if (!topics.isNull()) {
    if (!topics.isMap()) topics.fail("must be a map");
    const DdsTelemetryTopics d;
    c.topics.joint_states =
        parseTopic(topics, "joint_states", d.joint_states, kDefaultJointStatesTopic);
    c.topics.joint_commands =
        parseTopic(topics, "joint_commands", d.joint_commands, kDefaultJointCommandsTopic);
    c.topics.status = parseTopic(topics, "status", d.status, DdsTelemetryTopics{}.status);
    c.topics.diagnostics =
        parseTopic(topics, "diagnostics", d.diagnostics, DdsTelemetryTopics{}.diagnostics);
    topics.finish();
    const std::string* all[] = {&c.topics.joint_states, &c.topics.joint_commands, &c.topics.status,
                                &c.topics.diagnostics};
    for (size_t i = 0; i < 4; ++i) {
      for (size_t j = i + 1; j < 4; ++j) {
        require(all[i]->empty() || *all[i] != *all[j], topics,
                "topic '" + *all[i] + "' is named twice (each topic has its own type)");
      }
    }
  }

  // On the robot's own domain, the robot's topics belong to the HAL: publishing into them would
  // be a second commander (or a forged state) for the robot's readers. The process shares one
  // Cyclone domain per id (comms/dds/participant.hpp), so the XML must agree too.
  if (cfg.hal.type == "dds" && cfg.hal.dds &&
      cfg.hal.dds->participant.domain_id == c.participant.domain_id) {
    const DdsHalConfig& h = *cfg.hal.dds;
    const std::pair<const char*, const std::string*> named[] = {
        {"joint_states", &c.topics.joint_states},
        {"joint_commands", &c.topics.joint_commands},
        {"status", &c.topics.status},
        {"diagnostics", &c.topics.diagnostics}};
    for (const auto& [key, name] : named) {
      if (!name->empty() && (*name == h.state_topic || *name == h.command_topic)) {
        (topics.has(key) ? topics.child(key) : n)
            .fail("topic '" + *name + "' is the robot's own topic on domain " +
                  std::to_string(c.participant.domain_id) + " (hal.dds): name another");
      }
    }
    if (h.participant.config_file != c.participant.config_file) {
      (n.has("cyclonedds_config") ? n.child("cyclonedds_config") : n)
          .fail("domain " + std::to_string(c.participant.domain_id) +
                " is also hal.dds's, with another Cyclone config ('" + h.participant.config_file +
                "'): one process has one config per domain");
    }
  }
  n.finish();
  return c;
}

}  // namespace drift::config
