// Client text in requests: the limits every string field is held to and
// the short, escaped form in which an error message may quote it (issue 15,
// "limits that protect the tick"). An error never echoes more than
// kQuoteBytes of what a client sent: a long id once made the status
// message outgrow gRPC's metadata limit and the call hang.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "server/common/status.h"

namespace democap {

// Longest accepted values, in bytes (docs/ARCHITECTURE.md "Limits").
inline constexpr size_t kMaxIdBytes = 19;     // a positive int64 in decimal
inline constexpr size_t kMaxNameBytes = 200;  // session name, operator, assembly, workcell
inline constexpr size_t kQuoteBytes = 32;     // of client input quoted in a message

// `s` in single quotes, at most `max_bytes` of it, every byte outside
// printable ASCII as \xNN, then " ... (N bytes)" when cut.
std::string QuoteInput(std::string_view s, size_t max_bytes = kQuoteBytes);

// RFC 3629 UTF-8: no overlong forms, no surrogates, nothing above U+10FFFF.
// On failure `*bad_offset` (if given) is the first invalid byte's offset.
bool IsValidUtf8(std::string_view s, size_t* bad_offset = nullptr);

// INVALID_ARGUMENT naming `field` when `s` is not UTF-8 or is longer than
// `max_bytes`; OK otherwise.
Status CheckText(std::string_view s, std::string_view field, size_t max_bytes = kMaxNameBytes);

// A session id: canonical decimal (digits only, no sign, no leading zero,
// at most kMaxIdBytes), positive, within int64. The error names `field`.
Result<long long> ParseSessionId(std::string_view id, std::string_view field);

}  // namespace democap
