// The C++ tokenizer on the cases the Python reference tokenized
// (goldens/vision_encoder/tokenizer_cases.json; vision_encoder_test.py checks the same file).
#include "vision/encoder/tokenizer.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "encoder_test_util.hpp"
#include "policy/head/strict_json.hpp"

namespace drift::vision {
namespace {

// The head's strict JSON reader (policy/head/strict_json.hpp).
using policy::parseStrictJson;

struct Cases {
  std::vector<std::string> vocab;
  int max_tokens = 0;
  std::vector<std::pair<std::string, std::vector<std::int32_t>>> cases;
};

Cases loadCases() {
  const std::string path = test::goldenDir() + "/tokenizer_cases.json";
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  auto j = parseStrictJson(ss.str(), path);
  EXPECT_TRUE(j.ok()) << j.error();
  Cases c;
  if (!j) return c;
  c.max_tokens = static_cast<int>((*j)["max_text_tokens"].get<double>());
  for (const auto& w : (*j)["vocab"])
    c.vocab.push_back(w.get<std::string>());
  for (const auto& e : (*j)["cases"]) {
    std::vector<std::int32_t> ids;
    for (const auto& i : e["ids"])
      ids.push_back(static_cast<std::int32_t>(i.get<double>()));
    c.cases.emplace_back(e["text"].get<std::string>(), ids);
  }
  return c;
}

TEST(Tokenizer, MatchesPythonReference) {
  const Cases c = loadCases();
  ASSERT_GE(c.cases.size(), 10u);
  auto t = Tokenizer::create(c.vocab, c.max_tokens, "test");
  ASSERT_TRUE(t.ok()) << t.error();
  for (const auto& [text, ids] : c.cases) {
    EXPECT_EQ(t->tokenize(text), ids) << "text: \"" << text << "\"";
  }
}

TEST(Tokenizer, Rules) {
  auto t = Tokenizer::create({"<pad>", "<unk>", "pick", "red", "cube", "café", "2"}, 4, "test");
  ASSERT_TRUE(t.ok()) << t.error();
  using V = std::vector<std::int32_t>;
  EXPECT_EQ(t->tokenize(""), V{});
  EXPECT_EQ(t->tokenize(" \t\n.,;!"), V{});
  EXPECT_EQ(t->tokenize("PICK Red cUBE"), (V{2, 3, 4}));
  EXPECT_EQ(t->tokenize("pick,red;cube!"), (V{2, 3, 4}));
  EXPECT_EQ(t->tokenize("pick the red cube now"), (V{2, 1, 3, 4}));  // truncated to 4
  EXPECT_EQ(t->tokenize("Café"), (V{5}));                            // UTF-8 bytes stay in the word
  EXPECT_EQ(t->tokenize("CAFÉ"), (V{1}));                            // only ASCII is lowercased
  EXPECT_EQ(t->tokenize("cube2 2"), (V{1, 6}));                      // digits are word characters
  EXPECT_EQ(t->tokenize("red_cube"), (V{3, 4}));                     // '_' separates
  EXPECT_EQ(t->tokenize(std::string(1000, 'x') + " red"), (V{1, 3}));
  EXPECT_EQ(t->tokenize("<pad> <unk>"), (V{1, 1}));  // markers are not words
  // A smaller span caps the count; nothing is written past it.
  std::int32_t ids[3] = {-1, -1, -1};
  EXPECT_EQ(t->tokenize("pick red cube", std::span<std::int32_t>(ids, 2)), 2);
  EXPECT_EQ(ids[2], -1);
}

TEST(Tokenizer, RejectsBadVocabularies) {
  const auto err = [](std::vector<std::string> v) {
    auto t = Tokenizer::create(v, 8, "vocab.test");
    return t.ok() ? std::string("ok") : t.error();
  };
  EXPECT_NE(err({"<unk>", "<pad>", "a"}).find("must start with"), std::string::npos);
  EXPECT_NE(err({"<pad>"}).find("must start with"), std::string::npos);
  EXPECT_NE(err({"<pad>", "<unk>", "a", "a"}).find("appears twice"), std::string::npos);
  EXPECT_NE(err({"<pad>", "<unk>", "Red"}).find("\"Red\""), std::string::npos);
  EXPECT_NE(err({"<pad>", "<unk>", "two words"}).find("not one lowercase word"), std::string::npos);
  EXPECT_NE(err({"<pad>", "<unk>", ""}).find("not one lowercase word"), std::string::npos);
  EXPECT_NE(err({"<pad>", "<unk>", std::string(65, 'a')}).find("64 bytes"), std::string::npos);
  EXPECT_EQ(err({"<pad>", "<unk>", "ok", "é"}), "ok");
}

TEST(GoldenImages, HashMatchesPythonPinnedBytes) {
  // tools/reference/vision_encoder_test.py pins the same bytes of hash_image(1, 4, 2).
  const auto img = test::hashImage(1, 4, 2);
  ASSERT_EQ(img.size(), 48u);
  const std::vector<std::uint8_t> head(img.begin(), img.begin() + 8);
  EXPECT_EQ(head, (std::vector<std::uint8_t>{254, 79, 255, 166, 68, 48, 12, 248}));
}

}  // namespace
}  // namespace drift::vision
