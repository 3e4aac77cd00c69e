#include "config/yaml_node.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace drift::config {

YamlNode::YamlNode(YAML::Node node, std::string path, std::string file)
    : node_(std::move(node)), path_(std::move(path)), file_(std::move(file)) {}

std::string YamlNode::keyPath(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string YamlNode::where() const {
  std::ostringstream os;
  os << file_;
  if (node_) {
    const YAML::Mark m = node_.Mark();
    if (m.line >= 0) os << ":" << (m.line + 1) << ":" << (m.column + 1);
  }
  return os.str();
}

void YamlNode::fail(const std::string& message) const {
  throw ConfigError(where() + ": " + (path_.empty() ? std::string("<root>") : path_) + ": " +
                    message);
}

bool YamlNode::has(const std::string& key) const {
  return node_ && node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

YamlNode YamlNode::child(const std::string& key) {
  if (!node_ || !node_.IsMap()) fail("expected a map with key '" + key + "'");
  read_.insert(key);
  YAML::Node c = node_[key];
  if (!c.IsDefined() || c.IsNull()) fail("missing required key '" + key + "'");
  return YamlNode(c, keyPath(key), file_);
}

YamlNode YamlNode::childOr(const std::string& key) {
  read_.insert(key);
  if (!node_ || !node_.IsMap() || !node_[key].IsDefined()) {
    return YamlNode(YAML::Node(YAML::NodeType::Null), keyPath(key), file_);
  }
  return YamlNode(node_[key], keyPath(key), file_);
}

namespace {

template <typename I>
I parseInteger(const YamlNode& n) {
  if (!n.raw().IsScalar()) n.fail("expected an integer");
  const std::string s = n.raw().Scalar();
  try {
    size_t used = 0;
    if constexpr (std::is_signed_v<I>) {
      const long long v = std::stoll(s, &used, 0);
      if (used != s.size()) throw std::invalid_argument(s);
      if (v < std::numeric_limits<I>::min() || v > std::numeric_limits<I>::max()) {
        n.fail("integer " + s + " out of range");
      }
      return static_cast<I>(v);
    } else {
      if (!s.empty() && s[0] == '-') n.fail("expected a non-negative integer, got " + s);
      const unsigned long long v = std::stoull(s, &used, 0);
      if (used != s.size()) throw std::invalid_argument(s);
      if (v > std::numeric_limits<I>::max()) n.fail("integer " + s + " out of range");
      return static_cast<I>(v);
    }
  } catch (const std::invalid_argument&) {
    n.fail("expected an integer, got '" + s + "'");
  } catch (const std::out_of_range&) {
    n.fail("integer " + s + " out of range");
  }
}

double parseDouble(const YamlNode& n) {
  if (!n.raw().IsScalar()) n.fail("expected a number");
  const std::string s = n.raw().Scalar();
  double v = 0.0;
  try {
    size_t used = 0;
    v = std::stod(s, &used);
    if (used != s.size()) throw std::invalid_argument(s);
  } catch (const std::exception&) {
    n.fail("expected a number, got '" + s + "'");
  }
  if (!std::isfinite(v)) n.fail("expected a finite number, got '" + s + "'");
  return v;
}

}  // namespace

template <>
std::string YamlNode::as<std::string>() const {
  if (!node_.IsScalar()) fail("expected a string");
  return node_.Scalar();
}
template <>
double YamlNode::as<double>() const {
  return parseDouble(*this);
}
template <>
float YamlNode::as<float>() const {
  return static_cast<float>(parseDouble(*this));
}
template <>
int YamlNode::as<int>() const {
  return parseInteger<int>(*this);
}
template <>
int64_t YamlNode::as<int64_t>() const {
  return parseInteger<int64_t>(*this);
}
template <>
uint32_t YamlNode::as<uint32_t>() const {
  return parseInteger<uint32_t>(*this);
}
template <>
uint64_t YamlNode::as<uint64_t>() const {
  return parseInteger<uint64_t>(*this);
}
template <>
bool YamlNode::as<bool>() const {
  if (!node_.IsScalar()) fail("expected true or false");
  const std::string& s = node_.Scalar();
  if (s == "true" || s == "True" || s == "yes" || s == "on") return true;
  if (s == "false" || s == "False" || s == "no" || s == "off") return false;
  fail("expected true or false, got '" + s + "'");
}

template <typename T>
static std::vector<T> asVector(const YamlNode& n) {
  if (!n.raw().IsSequence()) n.fail("expected a list");
  std::vector<T> out;
  for (const YamlNode& e : n.elements())
    out.push_back(e.as<T>());
  return out;
}
template <>
std::vector<double> YamlNode::as<std::vector<double>>() const {
  return asVector<double>(*this);
}
template <>
std::vector<int> YamlNode::as<std::vector<int>>() const {
  return asVector<int>(*this);
}
template <>
std::vector<std::string> YamlNode::as<std::vector<std::string>>() const {
  return asVector<std::string>(*this);
}

template <typename T>
T YamlNode::get(const std::string& key) {
  return child(key).as<T>();
}
template <typename T>
T YamlNode::getOr(const std::string& key, const T& fallback) {
  YamlNode c = childOr(key);
  if (c.isNull()) return fallback;
  return c.as<T>();
}

#define DRIFT_YAML_INSTANTIATE(T)                  \
  template T YamlNode::get<T>(const std::string&); \
  template T YamlNode::getOr<T>(const std::string&, const T&);
DRIFT_YAML_INSTANTIATE(std::string)
DRIFT_YAML_INSTANTIATE(double)
DRIFT_YAML_INSTANTIATE(float)
DRIFT_YAML_INSTANTIATE(int)
DRIFT_YAML_INSTANTIATE(int64_t)
DRIFT_YAML_INSTANTIATE(uint32_t)
DRIFT_YAML_INSTANTIATE(uint64_t)
DRIFT_YAML_INSTANTIATE(bool)
DRIFT_YAML_INSTANTIATE(std::vector<double>)
DRIFT_YAML_INSTANTIATE(std::vector<int>)
DRIFT_YAML_INSTANTIATE(std::vector<std::string>)
#undef DRIFT_YAML_INSTANTIATE

std::vector<YamlNode> YamlNode::elements() const {
  if (!node_.IsSequence()) fail("expected a list");
  std::vector<YamlNode> out;
  for (size_t i = 0; i < node_.size(); ++i) {
    out.emplace_back(node_[i], path_ + "[" + std::to_string(i) + "]", file_);
  }
  return out;
}

std::vector<std::string> YamlNode::keys() const {
  if (!node_.IsMap()) fail("expected a map");
  std::vector<std::string> out;
  for (const auto& kv : node_)
    out.push_back(kv.first.as<std::string>());
  return out;
}

std::string YamlNode::getEnum(const std::string& key, const std::vector<std::string>& choices) {
  YamlNode c = child(key);
  const auto v = c.as<std::string>();
  for (const auto& ch : choices) {
    if (v == ch) return v;
  }
  std::string list;
  for (const auto& ch : choices)
    list += (list.empty() ? "" : ", ") + ch;
  c.fail("'" + v + "' is not one of: " + list);
}

std::string YamlNode::getEnumOr(const std::string& key, const std::vector<std::string>& choices,
                                const std::string& fallback) {
  if (!has(key)) {
    read_.insert(key);
    return fallback;
  }
  return getEnum(key, choices);
}

void YamlNode::finish() const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const auto k = kv.first.as<std::string>();
    if (read_.count(k) == 0) {
      YamlNode(kv.first, keyPath(k), file_).fail("unknown key '" + k + "'");
    }
  }
}

}  // namespace drift::config
