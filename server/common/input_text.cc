#include "server/common/input_text.h"

#include <charconv>
#include <cstdint>

namespace democap {

std::string QuoteInput(std::string_view s, size_t max_bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out = "'";
  const size_t n = s.size() < max_bytes ? s.size() : max_bytes;
  for (size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\' && c != '\'') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  out += "'";
  if (n < s.size()) out += " ... (" + std::to_string(s.size()) + " bytes)";
  return out;
}

bool IsValidUtf8(std::string_view s, size_t* bad_offset) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  size_t i = 0;
  while (i < n) {
    const unsigned char c = p[i];
    size_t len = 0;
    uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xe0) == 0xc0) {
      len = 2, cp = c & 0x1f;
    } else if ((c & 0xf0) == 0xe0) {
      len = 3, cp = c & 0x0f;
    } else if ((c & 0xf8) == 0xf0) {
      len = 4, cp = c & 0x07;
    } else {
      if (bad_offset) *bad_offset = i;
      return false;
    }
    bool ok = i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) {
      ok = (p[i + k] & 0xc0) == 0x80;
      cp = (cp << 6) | (p[i + k] & 0x3f);
    }
    static constexpr uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
    ok = ok && cp >= kMin[len] && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
    if (!ok) {
      if (bad_offset) *bad_offset = i;
      return false;
    }
    i += len;
  }
  return true;
}

Status CheckText(std::string_view s, std::string_view field, size_t max_bytes) {
  if (s.size() > max_bytes) {
    return InvalidArgument(std::string(field) + ": " + std::to_string(s.size()) +
                           " bytes, longer than " + std::to_string(max_bytes) + " (" +
                           QuoteInput(s) + ")");
  }
  size_t at = 0;
  if (!IsValidUtf8(s, &at)) {
    return InvalidArgument(std::string(field) + ": not valid UTF-8 (byte " + std::to_string(at) +
                           " of " + QuoteInput(s) + ")");
  }
  return Status::Ok();
}

Result<long long> ParseSessionId(std::string_view id, std::string_view field) {
  const std::string f(field);
  if (id.empty()) return InvalidArgument(f + ": missing session id");
  bool digits = id.size() <= kMaxIdBytes && id[0] != '0';
  for (char c : id) digits = digits && c >= '0' && c <= '9';
  long long v = 0;
  if (digits) {
    auto [p, ec] = std::from_chars(id.data(), id.data() + id.size(), v);
    digits = ec == std::errc() && p == id.data() + id.size() && v > 0;
  }
  if (!digits) {
    return InvalidArgument(f + ": " + QuoteInput(id) +
                           " is not a session id (a positive decimal integer without sign or "
                           "leading zeros, at most " +
                           std::to_string(kMaxIdBytes) + " digits)");
  }
  return v;
}

}  // namespace democap
