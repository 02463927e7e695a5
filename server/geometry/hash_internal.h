// FNV-1a 64 (Fowler–Noll–Vo; offset basis and prime from the reference
// description) over explicitly little-endian encoded values, so a hash or
// checksum is identical on every platform. Used by MeshHash and the collider
// cache file checksum.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace democap::geometry::internal {

class Fnv1a64 {
 public:
  void Byte(uint8_t b) {
    hash_ ^= b;
    hash_ *= kPrime;
  }
  void Bytes(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    for (size_t i = 0; i < size; ++i) Byte(p[i]);
  }
  void String(std::string_view s) { Bytes(s.data(), s.size()); }
  void U64(uint64_t v) {
    for (int i = 0; i < 8; ++i) Byte(static_cast<uint8_t>(v >> (8 * i)));
  }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i) Byte(static_cast<uint8_t>(v >> (8 * i)));
  }
  // -0.0 hashes as +0.0 so that equal geometry hashes equal.
  void Double(double v) { U64(std::bit_cast<uint64_t>(v == 0.0 ? 0.0 : v)); }
  uint64_t value() const { return hash_; }

 private:
  static constexpr uint64_t kOffsetBasis = 14695981039346656037ull;
  static constexpr uint64_t kPrime = 1099511628211ull;
  uint64_t hash_ = kOffsetBasis;
};

inline std::string Hex64(uint64_t v) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i) {
    s[i] = kDigits[v & 0xf];
    v >>= 4;
  }
  return s;
}

}  // namespace democap::geometry::internal
