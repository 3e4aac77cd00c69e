#include "policy/head/safetensors.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "policy/head/strict_json.hpp"

namespace drift::policy {

static_assert(std::endian::native == std::endian::little,
              "safetensors data is little-endian; a big-endian host needs byte swaps");

namespace {
// The reference implementation caps the header at 100 MB; a larger one is an attack or junk.
constexpr std::uint64_t kMaxHeaderBytes = 100u * 1024u * 1024u;
}  // namespace

struct SafetensorsFile::Storage {
  // Either an mmap of a file or an owned copy of bytes.
  void* map = nullptr;
  std::size_t map_size = 0;
  std::vector<std::byte> owned;
  const std::byte* bytes = nullptr;
  std::size_t size = 0;
  ~Storage() {
    if (map != nullptr) ::munmap(map, map_size);
  }
};

SafetensorsFile::~SafetensorsFile() = default;

const char* dtypeName(TensorDtype d) {
  switch (d) {
    case TensorDtype::kF32:
      return "F32";
    case TensorDtype::kBF16:
      return "BF16";
    case TensorDtype::kF16:
      return "F16";
  }
  return "?";
}

std::size_t dtypeSize(TensorDtype d) {
  return d == TensorDtype::kF32 ? 4 : 2;
}

std::string shapeString(const std::vector<std::size_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + "]";
}

Result<void> checkTensorSet(const SafetensorsFile& file,
                            const std::map<std::string, std::vector<std::size_t>>& expected,
                            const std::string& what) {
  const std::string& path = file.path();
  for (const auto& [name, shape] : expected) {
    const TensorInfo* t = file.find(name);
    if (!t) {
      return makeError(path + ": missing tensor '" + name + "' (shape " + shapeString(shape) + ")");
    }
    if (t->shape != shape) {
      return makeError(path + ": tensor '" + name + "' has shape " + shapeString(t->shape) +
                       " but the config in __metadata__ needs " + shapeString(shape));
    }
  }
  for (const auto& entry : file.tensors()) {
    if (!expected.count(entry.first)) {
      return makeError(path + ": unexpected tensor '" + entry.first + "' (not part of " + what +
                       ")");
    }
  }
  return checkFinite(file);
}

Result<void> checkFinite(const SafetensorsFile& file) {
  // A NaN/Inf weight makes every output non-finite: refused here rather than at every publish.
  std::vector<float> buf(4096);
  for (const auto& [name, t] : file.tensors()) {
    for (std::size_t first = 0; first < t.numel; first += buf.size()) {
      const std::size_t n = std::min(buf.size(), t.numel - first);
      auto r = file.readF32(t, first, n, buf.data());
      if (!r) return r;
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(buf[i])) {
          return makeError(file.path() + ": tensor '" + name + "' holds a non-finite value (" +
                           (std::isnan(buf[i]) ? "NaN" : "Inf") + ") at element " +
                           std::to_string(first + i) + "; refusing to load it");
        }
      }
    }
  }
  return {};
}

float bf16ToF32(std::uint16_t bits) {
  return std::bit_cast<float>(static_cast<std::uint32_t>(bits) << 16);
}

float f16ToF32(std::uint16_t h) {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  std::uint32_t exp = (h >> 10) & 0x1Fu;
  std::uint32_t mant = h & 0x3FFu;
  std::uint32_t out = 0;
  if (exp == 0x1F) {  // inf / nan keep their payload
    out = sign | 0x7F800000u | (mant << 13);
  } else if (exp != 0) {
    out = sign | ((exp + 112u) << 23) | (mant << 13);
  } else if (mant != 0) {  // subnormal half: renormalise into a normal float
    exp = 113;
    while ((mant & 0x400u) == 0) {
      mant <<= 1;
      --exp;
    }
    out = sign | (exp << 23) | ((mant & 0x3FFu) << 13);
  } else {
    out = sign;
  }
  return std::bit_cast<float>(out);
}

Result<SafetensorsFile> SafetensorsFile::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errnoError("cannot open weight file " + path);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    Error e = errnoError("cannot stat weight file " + path);
    ::close(fd);
    return e;
  }
  SafetensorsFile f;
  f.path_ = path;
  f.storage_ = std::make_unique<Storage>();
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size > 0) {
    void* m = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      Error e = errnoError("cannot mmap weight file " + path);
      ::close(fd);
      return e;
    }
    f.storage_->map = m;
    f.storage_->map_size = size;
    f.storage_->bytes = static_cast<const std::byte*>(m);
    f.storage_->size = size;
  }
  ::close(fd);  // the mapping stays valid without the descriptor
  auto r = f.parseHeader();
  if (!r) return makeError(r.error());
  return f;
}

Result<SafetensorsFile> SafetensorsFile::fromBytes(std::span<const std::byte> bytes,
                                                   const std::string& name) {
  SafetensorsFile f;
  f.path_ = name;
  f.storage_ = std::make_unique<Storage>();
  f.storage_->owned.assign(bytes.begin(), bytes.end());
  f.storage_->bytes = f.storage_->owned.data();
  f.storage_->size = f.storage_->owned.size();
  auto r = f.parseHeader();
  if (!r) return makeError(r.error());
  return f;
}

const TensorInfo* SafetensorsFile::find(const std::string& name) const {
  auto it = tensors_.find(name);
  return it == tensors_.end() ? nullptr : &it->second;
}

Result<void> SafetensorsFile::parseHeader() {
  const std::size_t size = storage_->size;
  const std::string where = path_;
  if (size < 8) {
    return makeError(where + ": truncated: " + std::to_string(size) +
                     " bytes, shorter than the 8-byte header length");
  }
  std::uint64_t header_len = 0;
  std::memcpy(&header_len, storage_->bytes, 8);
  if (header_len > kMaxHeaderBytes) {
    return makeError(where + ": header length " + std::to_string(header_len) +
                     " exceeds the 100 MB limit");
  }
  if (header_len > size - 8) {
    return makeError(where + ": truncated: header length " + std::to_string(header_len) +
                     " exceeds the " + std::to_string(size - 8) + " bytes after the length");
  }
  const auto hlen = static_cast<std::size_t>(header_len);
  const std::string_view text(reinterpret_cast<const char*>(storage_->bytes + 8), hlen);
  auto doc = parseStrictJson(text, where + " header");
  if (!doc) return makeError(doc.error());
  if (!doc->is_object()) return makeError(where + ": header is not a JSON object");
  data_ = storage_->bytes + 8 + hlen;
  data_size_ = size - 8 - hlen;

  for (const auto& [name, v] : doc->items()) {
    if (name == "__metadata__") {
      if (!v.is_object()) return makeError(where + ": __metadata__ is not an object");
      for (const auto& [k, mv] : v.items()) {
        if (!mv.is_string()) {
          return makeError(where + ": __metadata__ value for \"" + k + "\" is not a string");
        }
        metadata_[k] = mv.get_ref<const std::string&>();
      }
      continue;
    }
    const std::string tw = where + ": tensor '" + name + "'";
    if (!v.is_object()) return makeError(tw + ": entry is not an object");
    for (const auto& [k, unused] : v.items()) {
      (void)unused;
      if (k != "dtype" && k != "shape" && k != "data_offsets") {
        return makeError(tw + ": unknown field \"" + k + "\"");
      }
    }
    const Json* dt = findMember(v, "dtype");
    const Json* shape = findMember(v, "shape");
    const Json* offs = findMember(v, "data_offsets");
    if (!dt || !dt->is_string()) return makeError(tw + ": missing string field \"dtype\"");
    if (!shape || !shape->is_array()) return makeError(tw + ": missing array field \"shape\"");
    if (!offs || !offs->is_array() || offs->size() != 2) {
      return makeError(tw + ": \"data_offsets\" must be an array [begin, end]");
    }
    TensorInfo t;
    t.name = name;
    if (dt->get_ref<const std::string&>() == "F32") {
      t.dtype = TensorDtype::kF32;
    } else if (dt->get_ref<const std::string&>() == "BF16") {
      t.dtype = TensorDtype::kBF16;
    } else if (dt->get_ref<const std::string&>() == "F16") {
      t.dtype = TensorDtype::kF16;
    } else {
      return makeError(tw + ": unsupported dtype " + dt->get_ref<const std::string&>() +
                       " (expected F32, BF16 or F16)");
    }
    std::size_t numel = 1;
    for (const auto& d : *shape) {
      if (!isUnsignedInteger(d)) return makeError(tw + ": shape entries must be integers >= 0");
      const std::uint64_t n = d.get<std::uint64_t>();
      if (n != 0 && numel > std::numeric_limits<std::size_t>::max() / 8 / n) {
        return makeError(tw + ": shape product overflows");
      }
      numel *= static_cast<std::size_t>(n);
      t.shape.push_back(static_cast<std::size_t>(n));
    }
    t.numel = numel;
    const Json& b = (*offs)[0];
    const Json& e = (*offs)[1];
    if (!isUnsignedInteger(b) || !isUnsignedInteger(e)) {
      return makeError(tw + ": data_offsets must be integers >= 0");
    }
    if (b.get<std::uint64_t>() > e.get<std::uint64_t>()) {
      return makeError(tw + ": data_offsets begin " + std::to_string(b.get<std::uint64_t>()) +
                       " > end " + std::to_string(e.get<std::uint64_t>()));
    }
    if (e.get<std::uint64_t>() > data_size_) {
      return makeError(tw + ": data_offsets end " + std::to_string(e.get<std::uint64_t>()) +
                       " is past the end of the data (" + std::to_string(data_size_) +
                       " bytes): file truncated or corrupt");
    }
    t.begin = static_cast<std::size_t>(b.get<std::uint64_t>());
    t.end = static_cast<std::size_t>(e.get<std::uint64_t>());
    if (t.end - t.begin != numel * dtypeSize(t.dtype)) {
      return makeError(tw + ": " + std::to_string(t.end - t.begin) + " bytes for shape " +
                       shapeString(t.shape) + " of " + dtypeName(t.dtype) + " (needs " +
                       std::to_string(numel * dtypeSize(t.dtype)) + ")");
    }
    tensors_.emplace(name, std::move(t));
  }

  // Overlap check: sorted by begin, each non-empty tensor must start at or after the end
  // of the previous non-empty one.
  std::vector<const TensorInfo*> order;
  for (const auto& [n, t] : tensors_) {
    if (t.end > t.begin) order.push_back(&t);
  }
  std::sort(order.begin(), order.end(),
            [](const TensorInfo* a, const TensorInfo* b) { return a->begin < b->begin; });
  for (std::size_t i = 1; i < order.size(); ++i) {
    if (order[i]->begin < order[i - 1]->end) {
      return makeError(where + ": tensor '" + order[i]->name + "' overlaps tensor '" +
                       order[i - 1]->name + "' (bytes " + std::to_string(order[i]->begin) + " < " +
                       std::to_string(order[i - 1]->end) + ")");
    }
  }
  return {};
}

Result<void> SafetensorsFile::readF32(const TensorInfo& t, std::size_t first, std::size_t count,
                                      float* dst) const {
  if (first > t.numel || count > t.numel - first) {
    return makeError(path_ + ": tensor '" + t.name + "': read of " + std::to_string(count) +
                     " elements at " + std::to_string(first) + " is outside its " +
                     std::to_string(t.numel) + " elements");
  }
  if (count == 0) return {};
  const std::size_t es = dtypeSize(t.dtype);
  const std::byte* src = data_ + t.begin + first * es;
  switch (t.dtype) {
    case TensorDtype::kF32:
      std::memcpy(dst, src, count * 4);  // unaligned source: memcpy, never a cast
      break;
    case TensorDtype::kBF16:
      for (std::size_t i = 0; i < count; ++i) {
        std::uint16_t bits = 0;
        std::memcpy(&bits, src + 2 * i, 2);
        dst[i] = bf16ToF32(bits);
      }
      break;
    case TensorDtype::kF16:
      for (std::size_t i = 0; i < count; ++i) {
        std::uint16_t bits = 0;
        std::memcpy(&bits, src + 2 * i, 2);
        dst[i] = f16ToF32(bits);
      }
      break;
  }
  return {};
}

Result<std::vector<float>> SafetensorsFile::readAllF32(const TensorInfo& t) const {
  std::vector<float> out(t.numel);
  auto r = readF32(t, 0, t.numel, out.data());
  if (!r) return makeError(r.error());
  return out;
}

}  // namespace drift::policy
