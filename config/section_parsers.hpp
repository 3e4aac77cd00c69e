#pragma once
// Internal to config/: the parsers of the sections that need the core sections of the same file
// (robot, rates, rt, queue). Each throws ConfigError naming file:line:col and the key path;
// loadConfig() turns that into a Result.

#include "config/config.hpp"
#include "config/yaml_node.hpp"

namespace drift::config {

CanHalConfig parseCanHal(YamlNode n, const Config& cfg);
DdsHalConfig parseDdsHal(YamlNode n, const Config& cfg);
MujocoHalConfig parseMujocoHal(YamlNode n, const Config& cfg);
MujocoExpertConfig parseMujocoExpert(YamlNode n, const Config& cfg);
DdsQos parseDdsQos(YamlNode n, DdsQos base);
FeatureSourceConfig parseFeatures(YamlNode n, const Config& cfg, bool has_cameras);
WorkerConfig parsePolicyBuiltin(YamlNode n, const Config& cfg, const FeatureSourceConfig& features);
ExternalSourceConfig parsePolicyExternal(YamlNode n);
std::vector<CameraConfig> parseCameras(YamlNode list, const Config& cfg);
DdsTelemetryConfig parseDdsTelemetry(YamlNode n, const Config& cfg);

}  // namespace drift::config
