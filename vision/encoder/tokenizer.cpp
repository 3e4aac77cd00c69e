#include "vision/encoder/tokenizer.hpp"

#include <array>

namespace drift::vision {

namespace {
// Lookups copy the lowercased word into a stack buffer; a word longer than every vocabulary
// word cannot match and is <unk> without being copied.
constexpr std::size_t kMaxWordBytes = 64;

char lower(char c) noexcept {
  return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
}
}  // namespace

Result<Tokenizer> Tokenizer::create(const std::vector<std::string>& vocab, int max_text_tokens,
                                    const std::string& what) {
  if (vocab.size() < 2 || vocab[0] != "<pad>" || vocab[1] != "<unk>") {
    return makeError(what + ": vocab must start with \"<pad>\", \"<unk>\"");
  }
  if (vocab.size() > (1u << 20)) return makeError(what + ": vocab has more than 2^20 words");
  if (max_text_tokens < 0 || max_text_tokens > 4096) {
    return makeError(what + ": max_text_tokens must be in [0, 4096]");
  }
  Tokenizer t;
  t.max_tokens_ = max_text_tokens;
  t.vocab_size_ = static_cast<int>(vocab.size());
  for (std::size_t i = 2; i < vocab.size(); ++i) {
    const std::string& w = vocab[i];
    bool word = !w.empty() && w.size() <= kMaxWordBytes;
    for (char c : w) {
      word = word && isWordByte(static_cast<unsigned char>(c)) && lower(c) == c;
    }
    if (!word) {
      return makeError(what + ": vocab word " + std::to_string(i) + " \"" + w +
                       "\" is not one lowercase word of at most 64 bytes of [a-z0-9] or "
                       "non-ASCII UTF-8");
    }
    if (!t.index_.emplace(w, static_cast<std::int32_t>(i)).second) {
      return makeError(what + ": vocab word \"" + w + "\" appears twice");
    }
    t.longest_ = std::max(t.longest_, w.size());
  }
  return t;
}

int Tokenizer::tokenize(std::string_view text, std::span<std::int32_t> ids) const noexcept {
  // allocation-free: std::map::find with a string_view key (transparent comparator)
  const std::size_t cap = std::min(ids.size(), static_cast<std::size_t>(max_tokens_));
  std::array<char, kMaxWordBytes> buf{};
  std::size_t n = 0;
  std::size_t i = 0;
  while (i < text.size() && n < cap) {
    while (i < text.size() && !isWordByte(static_cast<unsigned char>(text[i])))
      ++i;
    if (i == text.size()) break;
    const std::size_t begin = i;
    while (i < text.size() && isWordByte(static_cast<unsigned char>(text[i])))
      ++i;
    const std::size_t len = i - begin;
    std::int32_t id = kUnkId;
    if (len <= longest_) {
      for (std::size_t k = 0; k < len; ++k)
        buf[k] = lower(text[begin + k]);
      auto it = index_.find(std::string_view(buf.data(), len));
      if (it != index_.end()) id = it->second;
    }
    ids[n++] = id;
  }
  return static_cast<int>(n);
}

std::vector<std::int32_t> Tokenizer::tokenize(std::string_view text) const {
  std::vector<std::int32_t> ids(static_cast<std::size_t>(max_tokens_));
  ids.resize(static_cast<std::size_t>(tokenize(text, std::span<std::int32_t>(ids))));
  return ids;
}

}  // namespace drift::vision
