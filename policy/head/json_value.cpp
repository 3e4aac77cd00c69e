#include "policy/head/json_value.hpp"

#include <cmath>
#include <cstdlib>

namespace drift::policy {

namespace {
// Deep nesting is never legitimate in our files and would recurse without bound.
constexpr int kMaxDepth = 64;
}  // namespace

const JsonValue* JsonValue::find(const std::string& key) const {
  if (kind_ != Kind::kObject) return nullptr;
  auto it = object_.find(key);
  return it == object_.end() ? nullptr : &it->second;
}

const char* JsonValue::kindName(Kind k) {
  switch (k) {
    case Kind::kNull:
      return "null";
    case Kind::kBool:
      return "bool";
    case Kind::kNumber:
      return "number";
    case Kind::kString:
      return "string";
    case Kind::kArray:
      return "array";
    case Kind::kObject:
      return "object";
  }
  return "?";
}

class JsonParser {
 public:
  JsonParser(std::string_view text, const std::string& what) : s_(text), what_(what) {}

  Result<JsonValue> parseDocument() {
    JsonValue v;
    if (!parseValue(v, 0)) return makeError(err_);
    skipSpace();
    if (pos_ != s_.size()) return makeError(fail("trailing characters after the JSON value"));
    return v;
  }

 private:
  std::string fail(const std::string& why) {
    return what_ + ": invalid JSON at byte " + std::to_string(pos_) + ": " + why;
  }
  bool setError(const std::string& why) {
    err_ = fail(why);
    return false;
  }
  void skipSpace() {
    while (pos_ < s_.size() &&
           (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) {
      ++pos_;
    }
  }
  bool literal(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) return setError("unknown literal");
    pos_ += word.size();
    return true;
  }

  bool parseValue(JsonValue& out, int depth) {
    if (depth > kMaxDepth) return setError("nesting deeper than 64");
    skipSpace();
    if (pos_ >= s_.size()) return setError("unexpected end of input");
    const char c = s_[pos_];
    switch (c) {
      case '{':
        return parseObject(out, depth);
      case '[':
        return parseArray(out, depth);
      case '"':
        out.kind_ = JsonValue::Kind::kString;
        return parseString(out.string_);
      case 't':
        out.kind_ = JsonValue::Kind::kBool;
        out.bool_ = true;
        return literal("true");
      case 'f':
        out.kind_ = JsonValue::Kind::kBool;
        out.bool_ = false;
        return literal("false");
      case 'n':
        out.kind_ = JsonValue::Kind::kNull;
        return literal("null");
      default:
        return parseNumber(out);
    }
  }

  bool parseObject(JsonValue& out, int depth) {
    out.kind_ = JsonValue::Kind::kObject;
    ++pos_;  // '{'
    skipSpace();
    if (pos_ < s_.size() && s_[pos_] == '}') {
      ++pos_;
      return true;
    }
    for (;;) {
      skipSpace();
      if (pos_ >= s_.size() || s_[pos_] != '"') return setError("expected a string key");
      std::string key;
      if (!parseString(key)) return false;
      skipSpace();
      if (pos_ >= s_.size() || s_[pos_] != ':') return setError("expected ':'");
      ++pos_;
      JsonValue v;
      if (!parseValue(v, depth + 1)) return false;
      if (!out.object_.emplace(key, std::move(v)).second) {
        return setError("duplicate key \"" + key + "\"");
      }
      skipSpace();
      if (pos_ >= s_.size()) return setError("unterminated object");
      if (s_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (s_[pos_] == '}') {
        ++pos_;
        return true;
      }
      return setError("expected ',' or '}'");
    }
  }

  bool parseArray(JsonValue& out, int depth) {
    out.kind_ = JsonValue::Kind::kArray;
    ++pos_;  // '['
    skipSpace();
    if (pos_ < s_.size() && s_[pos_] == ']') {
      ++pos_;
      return true;
    }
    for (;;) {
      JsonValue v;
      if (!parseValue(v, depth + 1)) return false;
      out.array_.push_back(std::move(v));
      skipSpace();
      if (pos_ >= s_.size()) return setError("unterminated array");
      if (s_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (s_[pos_] == ']') {
        ++pos_;
        return true;
      }
      return setError("expected ',' or ']'");
    }
  }

  static int hexDigit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  }

  bool parseHex4(unsigned& out) {
    if (pos_ + 4 > s_.size()) return setError("truncated \\u escape");
    out = 0;
    for (int i = 0; i < 4; ++i) {
      const int h = hexDigit(s_[pos_++]);
      if (h < 0) return setError("bad hex digit in \\u escape");
      out = out * 16u + static_cast<unsigned>(h);
    }
    return true;
  }

  static void appendUtf8(std::string& s, unsigned cp) {
    if (cp < 0x80) {
      s.push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      s.push_back(static_cast<char>(0xC0 | (cp >> 6)));
      s.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      s.push_back(static_cast<char>(0xE0 | (cp >> 12)));
      s.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      s.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else {
      s.push_back(static_cast<char>(0xF0 | (cp >> 18)));
      s.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
      s.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      s.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
  }

  bool parseString(std::string& out) {
    ++pos_;  // opening quote
    for (;;) {
      if (pos_ >= s_.size()) return setError("unterminated string");
      const char c = s_[pos_++];
      if (c == '"') return true;
      if (static_cast<unsigned char>(c) < 0x20) return setError("control character in string");
      if (c != '\\') {
        out.push_back(c);
        continue;
      }
      if (pos_ >= s_.size()) return setError("unterminated escape");
      const char e = s_[pos_++];
      switch (e) {
        case '"':
        case '\\':
        case '/':
          out.push_back(e);
          break;
        case 'b':
          out.push_back('\b');
          break;
        case 'f':
          out.push_back('\f');
          break;
        case 'n':
          out.push_back('\n');
          break;
        case 'r':
          out.push_back('\r');
          break;
        case 't':
          out.push_back('\t');
          break;
        case 'u': {
          unsigned cp = 0;
          if (!parseHex4(cp)) return false;
          if (cp >= 0xD800 && cp <= 0xDBFF) {  // surrogate pair
            if (pos_ + 2 > s_.size() || s_[pos_] != '\\' || s_[pos_ + 1] != 'u') {
              return setError("unpaired surrogate");
            }
            pos_ += 2;
            unsigned lo = 0;
            if (!parseHex4(lo)) return false;
            if (lo < 0xDC00 || lo > 0xDFFF) return setError("bad low surrogate");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
            return setError("unpaired surrogate");
          }
          appendUtf8(out, cp);
          break;
        }
        default:
          return setError("unknown escape");
      }
    }
  }

  bool parseNumber(JsonValue& out) {
    const std::size_t start = pos_;
    bool plain_uint = true;
    if (pos_ < s_.size() && s_[pos_] == '-') {
      plain_uint = false;
      ++pos_;
    }
    const std::size_t digits_start = pos_;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9')
      ++pos_;
    const std::size_t n_digits = pos_ - digits_start;
    if (n_digits == 0) return setError("expected a value");
    if (n_digits > 1 && s_[digits_start] == '0') return setError("leading zero in number");
    if (pos_ < s_.size() && s_[pos_] == '.') {
      plain_uint = false;
      ++pos_;
      const std::size_t f = pos_;
      while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9')
        ++pos_;
      if (pos_ == f) return setError("digits expected after '.'");
    }
    if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      plain_uint = false;
      ++pos_;
      if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
      const std::size_t f = pos_;
      while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9')
        ++pos_;
      if (pos_ == f) return setError("digits expected in exponent");
    }
    out.kind_ = JsonValue::Kind::kNumber;
    const std::string lit(s_.substr(start, pos_ - start));
    out.number_ = std::strtod(lit.c_str(), nullptr);
    if (plain_uint && n_digits <= 20) {
      std::uint64_t v = 0;
      bool overflow = false;
      for (std::size_t i = digits_start; i < pos_; ++i) {
        const auto d = static_cast<std::uint64_t>(s_[i] - '0');
        if (v > (UINT64_MAX - d) / 10) {
          overflow = true;
          break;
        }
        v = v * 10 + d;
      }
      out.is_uint_ = !overflow;
      out.uint_ = v;
    }
    return true;
  }

  std::string_view s_;
  const std::string& what_;
  std::size_t pos_ = 0;
  std::string err_;
};

Result<JsonValue> parseJson(std::string_view text, const std::string& what) {
  JsonParser p(text, what);
  return p.parseDocument();
}

}  // namespace drift::policy
