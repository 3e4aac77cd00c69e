// parseStrictJson: what nlohmann-json alone would accept but an untrusted weights or stats file
// must not (duplicate keys, deep nesting), and errors that name the source and the byte.
#include "policy/head/strict_json.hpp"

#include <gtest/gtest.h>

#include <string>

namespace drift::policy {
namespace {

std::string errorOf(const std::string& text) {
  auto r = parseStrictJson(text, "stats.json");
  EXPECT_FALSE(r.ok()) << text;
  return r.ok() ? std::string() : r.error();
}

TEST(StrictJson, ParsesOneValueWithItsTypes) {
  auto r = parseStrictJson(" {\"a\":[1,2.5,-3],\"b\":\"x\",\"c\":null,\"d\":true} \n", "t");
  ASSERT_TRUE(r.ok()) << r.error();
  const Json& j = r.value();
  ASSERT_TRUE(j.is_object());
  EXPECT_TRUE(isUnsignedInteger(j["a"][0]));
  EXPECT_EQ(j["a"][0].get<std::uint64_t>(), 1U);
  EXPECT_FALSE(isUnsignedInteger(j["a"][1]));  // a fraction
  EXPECT_FALSE(isUnsignedInteger(j["a"][2]));  // a sign
  EXPECT_EQ(j["a"][1].get<double>(), 2.5);
  EXPECT_EQ(j["b"].get<std::string>(), "x");
  EXPECT_TRUE(j["c"].is_null());
  ASSERT_NE(findMember(j, "d"), nullptr);
  EXPECT_EQ(findMember(j, "e"), nullptr);
  EXPECT_EQ(findMember(j["a"], "d"), nullptr);  // not an object
}

TEST(StrictJson, ExponentsAndHugeIntegersAreNotUnsignedIntegers) {
  auto r = parseStrictJson("[1e3, 18446744073709551616, 18446744073709551615]", "t");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(isUnsignedInteger(r.value()[0]));
  EXPECT_FALSE(isUnsignedInteger(r.value()[1]));  // does not fit in uint64
  EXPECT_TRUE(isUnsignedInteger(r.value()[2]));
}

TEST(StrictJson, DuplicateKeysAreRejectedByName) {
  const std::string e = errorOf("{\"state\":1,\"action\":2,\"state\":3}");
  EXPECT_NE(e.find("stats.json: invalid JSON"), std::string::npos) << e;
  EXPECT_NE(e.find("duplicate key \"state\""), std::string::npos) << e;
  // The same key in two different objects is fine.
  EXPECT_TRUE(parseStrictJson("{\"a\":{\"k\":1},\"b\":{\"k\":2}}", "t").ok());
}

TEST(StrictJson, NestingIsBoundedAt64) {
  EXPECT_TRUE(parseStrictJson(std::string(64, '[') + std::string(64, ']'), "t").ok());
  EXPECT_NE(errorOf(std::string(65, '[') + std::string(65, ']')).find("nesting deeper than 64"),
            std::string::npos);
}

TEST(StrictJson, SyntaxErrorsNameTheByte) {
  const std::string e = errorOf("{\"a\": tru}");
  EXPECT_NE(e.find("stats.json: invalid JSON at byte "), std::string::npos) << e;
  EXPECT_NE(errorOf("{\"a\":1} x").find("invalid JSON at byte"), std::string::npos);  // trailing
  EXPECT_NE(errorOf("").find("invalid JSON"), std::string::npos);
  EXPECT_NE(errorOf("{\"a\":\"\xff\"}").find("invalid JSON"), std::string::npos);  // bad UTF-8
  EXPECT_NE(errorOf("{\"a\":1,}").find("invalid JSON"), std::string::npos);
  EXPECT_NE(errorOf("[NaN]").find("invalid JSON"), std::string::npos);
}

}  // namespace
}  // namespace drift::policy
