#pragma once
// The built-in encoder's word tokenizer; the rules are those of split_words()/tokenize() in
// tools/reference/vision_encoder.py, and tests/unit/encoder checks both on the same cases:
//   - ASCII letters are lowercased; nothing else is changed;
//   - words are maximal runs of word bytes: ASCII letters and digits and every byte >= 0x80
//     (so a UTF-8 word such as "café" stays one word); every other byte separates words;
//   - a word not in the vocabulary is <unk> (id 1); <pad> (id 0) is never produced;
//   - only the first max_text_tokens words are kept.

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "base/result.hpp"

namespace drift::vision {

inline constexpr std::int32_t kPadId = 0;
inline constexpr std::int32_t kUnkId = 1;

class Tokenizer {
 public:
  // vocab[0] must be "<pad>", vocab[1] "<unk>", the others unique single lowercase words
  // under the rules above. `what` names the source in errors. Setup only.
  static Result<Tokenizer> create(const std::vector<std::string>& vocab, int max_text_tokens,
                                  const std::string& what);

  int maxTokens() const noexcept { return max_tokens_; }
  int vocabSize() const noexcept { return vocab_size_; }

  // Writes the ids of the first min(ids.size(), max_text_tokens) words into ids and
  // returns how many. Allocation-free, so it may run on the inference thread when the
  // instruction changes. RT-safe.
  int tokenize(std::string_view text, std::span<std::int32_t> ids) const noexcept;
  // The same into a new vector (setup code).
  std::vector<std::int32_t> tokenize(std::string_view text) const;

  static bool isWordByte(unsigned char b) noexcept {
    return (b >= '0' && b <= '9') || (b >= 'a' && b <= 'z') || (b >= 'A' && b <= 'Z') || b >= 0x80;
  }

 private:
  std::map<std::string, std::int32_t, std::less<>> index_;  // transparent: string_view lookup
  std::size_t longest_ = 0;                                 // longest vocabulary word, bytes
  int max_tokens_ = 0;
  int vocab_size_ = 0;
};

}  // namespace drift::vision
