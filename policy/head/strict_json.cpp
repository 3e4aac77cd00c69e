#include "policy/head/strict_json.hpp"

#include <set>
#include <vector>

namespace drift::policy {

namespace {

constexpr std::size_t kMaxDepth = 64;

// First pass over the text: nlohmann's SAX events, to reject what its DOM parser accepts
// (duplicate keys, deep nesting) before the DOM is built.
class StrictnessCheck final : public nlohmann::json_sax<Json> {
 public:
  std::string error;  // empty = fine
  std::size_t error_at = 0;

  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override {
    keys_.emplace_back();
    return deeper();
  }
  bool key(string_t& k) override {
    if (!keys_.back().insert(k).second) return fail("duplicate key \"" + k + "\"");
    return true;
  }
  bool end_object() override {
    keys_.pop_back();
    --depth_;
    return true;
  }
  bool start_array(std::size_t) override { return deeper(); }
  bool end_array() override {
    --depth_;
    return true;
  }
  bool parse_error(std::size_t position, const std::string&,
                   const nlohmann::detail::exception& ex) override {
    error_at = position;
    error = ex.what();
    // "[json.exception.parse_error.101] parse error at line 1, column 5: syntax error ..."
    if (const auto colon = error.find(": "); colon != std::string::npos) {
      error = error.substr(colon + 2);
    }
    // nlohmann's wording for a second value after the first one.
    if (error.find("expected end of input") != std::string::npos) {
      error = "trailing characters after the JSON value (" + error + ")";
    }
    return false;
  }

 private:
  bool deeper() {
    if (++depth_ > kMaxDepth) return fail("nesting deeper than 64");
    return true;
  }
  bool fail(std::string why) {
    error = std::move(why);
    return false;  // stops the parse; the position is not known to SAX callbacks
  }
  std::vector<std::set<std::string>> keys_;
  std::size_t depth_ = 0;
};

}  // namespace

Result<Json> parseStrictJson(std::string_view text, const std::string& what) {
  StrictnessCheck check;
  // strict = true: the whole input must be one value (trailing characters are an error).
  const bool ok = Json::sax_parse(text.begin(), text.end(), &check,
                                  nlohmann::detail::input_format_t::json, true, false);
  if (!ok) {
    const std::string at = check.error_at != 0 ? " at byte " + std::to_string(check.error_at) : "";
    return makeError(what + ": invalid JSON" + at + ": " +
                     (check.error.empty() ? std::string("rejected") : check.error));
  }
  try {
    return Json::parse(text.begin(), text.end(), nullptr, true, false);
  } catch (const Json::exception& e) {
    // Unreachable after the SAX pass accepted the text; kept so nothing escapes as a throw.
    return makeError(what + ": invalid JSON: " + e.what());
  }
}

}  // namespace drift::policy
