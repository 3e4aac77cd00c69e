#pragma once
// Strict JSON parsing for untrusted files (the safetensors header, the normalizer stats, the
// encoder's metadata config) with nlohmann-json: one value, nothing after it, no duplicate
// keys (nlohmann alone would keep the last one silently), nesting at most 64 deep, valid
// UTF-8. Every error names the source and the byte offset. nlohmann throws; this is the
// boundary where that becomes a Result. Setup-time only; allocates freely.

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "base/result.hpp"

namespace drift::policy {

using Json = nlohmann::json;  // objects keep their keys sorted

// Parses exactly one JSON value (surrounding whitespace allowed). `what` names the source in
// error messages, e.g. "head.safetensors header".
Result<Json> parseStrictJson(std::string_view text, const std::string& what);

// A number written as a plain non-negative integer literal (no sign, fraction or exponent)
// that fits in uint64: what safetensors shapes and offsets must be.
inline bool isUnsignedInteger(const Json& v) {
  return v.is_number_unsigned();
}

// "object", "array", "string", "number", "boolean", "null" (for error messages).
inline const char* kindName(const Json& v) {
  return v.type_name();
}

// The member `key` of an object, or nullptr (also when `obj` is not an object).
inline const Json* findMember(const Json& obj, const std::string& key) {
  if (!obj.is_object()) return nullptr;
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

}  // namespace drift::policy
