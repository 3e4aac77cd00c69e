#pragma once
// Strict YAML reading for every config section (core, HALs, policy).
//
// A YamlNode remembers its key path ("hal.can.buses[1].name") so that every error names the
// key and the line/column it came from. Every key a section reads is recorded; finish() then
// rejects keys nobody read (typos must not be silently ignored on a robot).

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace drift::config {

// Thrown only while parsing (never on the RT path); loadConfig() turns it into a Result.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class YamlNode {
 public:
  YamlNode(YAML::Node node, std::string path, std::string file);

  const std::string& path() const { return path_; }
  const YAML::Node& raw() const { return node_; }
  bool has(const std::string& key) const;
  bool isMap() const { return node_.IsMap(); }
  bool isSequence() const { return node_.IsSequence(); }
  bool isScalar() const { return node_.IsScalar(); }

  // Required / optional children. Marks the key as read.
  YamlNode child(const std::string& key);
  YamlNode childOr(const std::string& key);  // null node if missing
  bool isNull() const { return !node_ || node_.IsNull(); }

  template <typename T>
  T get(const std::string& key);
  template <typename T>
  T getOr(const std::string& key, const T& fallback);

  // Scalar value of this node itself.
  template <typename T>
  T as() const;

  std::vector<YamlNode> elements() const;  // this node must be a sequence
  std::vector<std::string> keys() const;   // this node must be a map

  // One of `choices`; the error lists them.
  std::string getEnum(const std::string& key, const std::vector<std::string>& choices);
  std::string getEnumOr(const std::string& key, const std::vector<std::string>& choices,
                        const std::string& fallback);

  // Throws ConfigError naming the first key of this map that was never read.
  void finish() const;
  // Mark a key as handled elsewhere (for example an unselected HAL section).
  void skip(const std::string& key) { read_.insert(key); }

  // "file:line:col: key.path: message" for this node.
  [[noreturn]] void fail(const std::string& message) const;
  std::string where() const;

 private:
  std::string keyPath(const std::string& key) const;
  YAML::Node node_;
  std::string path_;
  std::string file_;
  std::set<std::string> read_;
};

// Requires `ok`, otherwise fails at `node` with `message` (range checks in parsers).
inline void require(bool ok, const YamlNode& node, const std::string& message) {
  if (!ok) node.fail(message);
}

}  // namespace drift::config
