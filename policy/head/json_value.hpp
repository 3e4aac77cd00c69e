#pragma once
// A small, strict JSON reader for the safetensors header and the normalizer stats file.
// Untrusted input (the fuzzer feeds it arbitrary bytes): nesting depth and sizes are bounded
// and every error names the byte offset. Setup-time only; allocates freely.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "config/result.hpp"

namespace drift::policy {

class JsonValue {
 public:
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject };

  Kind kind() const { return kind_; }
  bool isNull() const { return kind_ == Kind::kNull; }
  bool isBool() const { return kind_ == Kind::kBool; }
  bool isNumber() const { return kind_ == Kind::kNumber; }
  bool isString() const { return kind_ == Kind::kString; }
  bool isArray() const { return kind_ == Kind::kArray; }
  bool isObject() const { return kind_ == Kind::kObject; }

  bool boolValue() const { return bool_; }
  double number() const { return number_; }
  // True when the number was written as a plain non-negative integer literal (no sign,
  // fraction or exponent) that fits in uint64: safetensors shapes and offsets must be.
  bool isUnsignedInteger() const { return kind_ == Kind::kNumber && is_uint_; }
  std::uint64_t unsignedValue() const { return uint_; }
  const std::string& string() const { return string_; }
  const std::vector<JsonValue>& array() const { return array_; }
  // Keys in sorted order; duplicates are rejected by the parser.
  const std::map<std::string, JsonValue>& object() const { return object_; }
  const JsonValue* find(const std::string& key) const;

  static const char* kindName(Kind k);

 private:
  friend class JsonParser;
  Kind kind_ = Kind::kNull;
  bool bool_ = false;
  bool is_uint_ = false;
  double number_ = 0.0;
  std::uint64_t uint_ = 0;
  std::string string_;
  std::vector<JsonValue> array_;
  std::map<std::string, JsonValue> object_;
};

// Parses exactly one JSON value (surrounding whitespace allowed). `what` names the source in
// error messages, e.g. "head.safetensors header".
Result<JsonValue> parseJson(std::string_view text, const std::string& what);

}  // namespace drift::policy
