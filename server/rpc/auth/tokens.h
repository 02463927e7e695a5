// Named tokens with roles (issue 15 item 2): the tokens file, its salted
// hashes, and checking a presented token against them.
//
// A token is "NAME.SECRET" (SECRET: 64 hex digits from OpenSSL's RAND_bytes);
// the file keeps per line
//   NAME ROLE SESSIONS ITERATIONS SALT_HEX HASH_HEX
// with HASH = PBKDF2-HMAC-SHA256(SECRET, SALT, ITERATIONS, 32 bytes) (OpenSSL's
// PKCS5_PBKDF2_HMAC, libssl-dev). SESSIONS is "*" (any) or a comma list of
// session ids, and only limits a tracker. '#' starts a comment line.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "server/common/status.h"

namespace democap::rpc::auth {

// In order of what they may do; tracker and viewer are side by side (a
// tracker streams but cannot read the archive, a viewer the reverse).
enum class Role { kTracker, kViewer, kOperator, kAdmin };

const char* RoleName(Role role);
// INVALID_ARGUMENT naming `text` unless tracker, viewer, operator or admin.
Result<Role> ParseRole(std::string_view text);

struct TokenEntry {
  std::string name;  // [A-Za-z0-9_-], 1..64
  Role role = Role::kViewer;
  bool all_sessions = true;    // SESSIONS "*"
  std::set<int64_t> sessions;  // else these
  int iterations = 0;
  std::string salt, hash;  // raw bytes
};

inline constexpr int kDefaultIterations = 100000;

// INVALID_ARGUMENT naming the character, or the length, of a bad name.
Status CheckTokenName(std::string_view name);

// Parses "*" or "3,7,12" (canonical ids).
Status ParseSessionList(std::string_view text, TokenEntry* entry);

// Reads a tokens file; errors name the file and line. Duplicate names are an error.
Result<std::vector<TokenEntry>> LoadTokens(const std::string& path);

// A new token for `entry` (name, role and sessions filled): fills salt,
// iterations and hash, returns the token "NAME.SECRET" to give the client.
Result<std::string> MintToken(TokenEntry* entry, int iterations = kDefaultIterations);

// The file line of an entry (no newline).
std::string FormatEntry(const TokenEntry& entry);

// Appends `entry` to `path` (created mode 600 if missing); ALREADY_EXISTS if
// its name is taken there.
Status AppendToken(const std::string& path, const TokenEntry& entry);

// PBKDF2 of `secret` with the entry's salt and iterations equals its hash
// (constant-time compare).
bool VerifySecret(const TokenEntry& entry, std::string_view secret);

// SHA-256 of `data` (raw 32 bytes): the verified-token cache's key.
std::string Sha256(std::string_view data);

}  // namespace democap::rpc::auth
