#include "server/rpc/auth/tokens.h"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <unistd.h>

#include <cctype>
#include <fstream>
#include <sstream>

#include "server/common/input_text.h"

namespace democap::rpc::auth {
namespace {

std::string Hex(std::string_view bytes) {
  static const char* kDigits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    out += kDigits[c >> 4];
    out += kDigits[c & 15];
  }
  return out;
}

bool Unhex(std::string_view hex, std::string* out) {
  if (hex.size() % 2) return false;
  out->clear();
  for (size_t i = 0; i < hex.size(); i += 2) {
    int v = 0;
    for (char c : hex.substr(i, 2)) {
      v <<= 4;
      if (c >= '0' && c <= '9')
        v |= c - '0';
      else if (c >= 'a' && c <= 'f')
        v |= c - 'a' + 10;
      else
        return false;
    }
    out->push_back(static_cast<char>(v));
  }
  return true;
}

std::string Pbkdf2(std::string_view secret, const std::string& salt, int iterations) {
  std::string key(32, '\0');
  PKCS5_PBKDF2_HMAC(secret.data(), static_cast<int>(secret.size()),
                    reinterpret_cast<const unsigned char*>(salt.data()),
                    static_cast<int>(salt.size()), iterations, EVP_sha256(),
                    static_cast<int>(key.size()), reinterpret_cast<unsigned char*>(key.data()));
  return key;
}

std::string RandomBytes(int n) {
  std::string out(n, '\0');
  DEMOCAP_CHECK(RAND_bytes(reinterpret_cast<unsigned char*>(out.data()), n) == 1)
      << "OpenSSL RAND_bytes failed";
  return out;
}

}  // namespace

const char* RoleName(Role role) {
  switch (role) {
    case Role::kTracker:
      return "tracker";
    case Role::kViewer:
      return "viewer";
    case Role::kOperator:
      return "operator";
    case Role::kAdmin:
      return "admin";
  }
  return "?";
}

Result<Role> ParseRole(std::string_view text) {
  for (Role r : {Role::kTracker, Role::kViewer, Role::kOperator, Role::kAdmin})
    if (text == RoleName(r)) return r;
  return InvalidArgument("role " + QuoteInput(text) +
                         ": must be tracker, viewer, operator or admin");
}

Status CheckTokenName(std::string_view name) {
  if (name.empty() || name.size() > 64)
    return InvalidArgument("token name " + QuoteInput(name) + ": must be 1..64 characters");
  for (char c : name)
    if (!(isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      return InvalidArgument("token name " + QuoteInput(name) +
                             ": only letters, digits, '_' and '-'");
  return Status();
}

Status ParseSessionList(std::string_view text, TokenEntry* entry) {
  entry->sessions.clear();
  entry->all_sessions = text == "*";
  if (entry->all_sessions) return Status();
  size_t start = 0;
  for (;;) {
    const size_t comma = text.find(',', start);
    const auto part = text.substr(start, comma == std::string_view::npos ? comma : comma - start);
    auto id = ParseSessionId(part, "sessions");
    if (!id.ok()) return id.status();
    entry->sessions.insert(*id);
    if (comma == std::string_view::npos) return Status();
    start = comma + 1;
  }
}

Result<std::vector<TokenEntry>> LoadTokens(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound("tokens file " + path + ": cannot be read");
  std::vector<TokenEntry> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    TokenEntry e;
    std::string role, sessions, salt, hash, extra;
    if (!(words >> e.name >> role >> sessions >> e.iterations >> salt >> hash) || (words >> extra))
      return InvalidArgument(where + "expected NAME ROLE SESSIONS ITERATIONS SALT_HEX HASH_HEX");
    if (Status s = CheckTokenName(e.name); !s.ok()) return InvalidArgument(where + s.message());
    auto r = ParseRole(role);
    if (!r.ok()) return InvalidArgument(where + r.status().message());
    e.role = *r;
    if (Status s = ParseSessionList(sessions, &e); !s.ok())
      return InvalidArgument(where + s.message());
    if (e.iterations < 1000 || e.iterations > 10000000)
      return InvalidArgument(where + "ITERATIONS must be 1000..10000000");
    if (!Unhex(salt, &e.salt) || e.salt.size() < 8 || !Unhex(hash, &e.hash) || e.hash.size() != 32)
      return InvalidArgument(where + "SALT_HEX (>= 8 bytes) or HASH_HEX (32 bytes) is not hex");
    for (const auto& other : out)
      if (other.name == e.name) return InvalidArgument(where + "token '" + e.name + "' twice");
    out.push_back(std::move(e));
  }
  return out;
}

Result<std::string> MintToken(TokenEntry* entry, int iterations) {
  if (Status s = CheckTokenName(entry->name); !s.ok()) return s;
  const std::string secret = Hex(RandomBytes(32));
  entry->salt = RandomBytes(16);
  entry->iterations = iterations;
  entry->hash = Pbkdf2(secret, entry->salt, iterations);
  return entry->name + "." + secret;
}

std::string FormatEntry(const TokenEntry& e) {
  std::string sessions;
  if (e.all_sessions) {
    sessions = "*";
  } else {
    for (int64_t id : e.sessions) sessions += (sessions.empty() ? "" : ",") + std::to_string(id);
  }
  return e.name + " " + RoleName(e.role) + " " + sessions + " " + std::to_string(e.iterations) +
         " " + Hex(e.salt) + " " + Hex(e.hash);
}

Status AppendToken(const std::string& path, const TokenEntry& entry) {
  if (access(path.c_str(), F_OK) == 0) {
    auto existing = LoadTokens(path);
    if (!existing.ok()) return existing.status();
    for (const auto& e : *existing)
      if (e.name == entry.name)
        return AlreadyExists("token '" + entry.name + "' is already in " + path);
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  if (fd < 0) return IoError("tokens file " + path + ": cannot be written");
  std::string line = FormatEntry(entry) + "\n";
  const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  ::close(fd);
  if (!ok) return IoError("tokens file " + path + ": write failed");
  return Status();
}

bool VerifySecret(const TokenEntry& entry, std::string_view secret) {
  const std::string key = Pbkdf2(secret, entry.salt, entry.iterations);
  return key.size() == entry.hash.size() &&
         CRYPTO_memcmp(key.data(), entry.hash.data(), key.size()) == 0;
}

std::string Sha256(std::string_view data) {
  std::string out(32, '\0');
  unsigned int n = 0;
  EVP_Digest(data.data(), data.size(), reinterpret_cast<unsigned char*>(out.data()), &n,
             EVP_sha256(), nullptr);
  return out;
}

}  // namespace democap::rpc::auth
