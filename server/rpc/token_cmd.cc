// `democap-server token add|list`: makes and shows the tokens file
// (server/rpc/auth/tokens.h). The token itself is printed once, on add;
// the file keeps only its salted PBKDF2 hash.
#include <cstdio>
#include <string>

#include "server/common/flags.h"
#include "server/rpc/auth/tokens.h"

namespace democap::rpc {

int RunTokenCommand(int argc, char** argv) {
  Flags flags(
      "democap-server token add NAME --role ROLE [--sessions IDS] [--tokens FILE]\n"
      "       democap-server token list [--tokens FILE]",
      "Adds a named token with a role (tracker, viewer, operator, admin) to the tokens file\n"
      "and prints the token (NAME.SECRET) once; or lists the file's names and roles.");
  flags.Add("tokens", "FILE", "tokens", "the tokens file (created mode 600 if missing)");
  flags.Add("role", "ROLE", "", "tracker, viewer, operator or admin");
  flags.Add("sessions", "IDS", "*",
            "a tracker's sessions: '*' (any) or ids separated by commas, e.g. 3,7");
  if (auto s = flags.Parse(argc, argv, 2); !s.ok()) {
    std::fprintf(stderr, "democap-server token: %s\n", s.message().c_str());
    return 2;
  }
  if (flags.help_requested()) {
    std::fputs(flags.Help().c_str(), stdout);
    return 0;
  }
  const auto& args = flags.positionals();
  const std::string file = flags.Get("tokens");
  if (args.size() == 1 && args[0] == "list") {
    auto tokens = auth::LoadTokens(file);
    if (!tokens.ok()) {
      std::fprintf(stderr, "democap-server token list: %s\n", tokens.status().message().c_str());
      return 1;
    }
    for (const auto& e : *tokens) {
      std::string line = auth::FormatEntry(e);
      // NAME ROLE SESSIONS: the hash is of no use to a reader.
      for (int words = 0, i = 0; i < static_cast<int>(line.size()); ++i)
        if (line[i] == ' ' && ++words == 3) line.resize(i);
      std::printf("%s\n", line.c_str());
    }
    return 0;
  }
  if (args.size() != 2 || args[0] != "add") {
    std::fprintf(stderr, "democap-server token: expected 'add NAME --role ROLE' or 'list'\n");
    return 2;
  }
  auth::TokenEntry entry;
  entry.name = args[1];
  auto role = auth::ParseRole(flags.Get("role"));
  Status s = role.ok() ? auth::ParseSessionList(flags.Get("sessions"), &entry) : role.status();
  if (s.ok()) {
    entry.role = *role;
    if (!entry.all_sessions && entry.role != auth::Role::kTracker)
      s = InvalidArgument("--sessions: only a tracker token is limited to sessions");
  }
  auto token = s.ok() ? auth::MintToken(&entry) : Result<std::string>(s);
  if (token.ok()) s = auth::AppendToken(file, entry);
  if (!token.ok() || !s.ok()) {
    std::fprintf(stderr, "democap-server token add: %s\n",
                 (token.ok() ? s : token.status()).message().c_str());
    return token.ok() && s.code() != Code::kInvalidArgument ? 1 : 2;
  }
  std::printf("%s\n", token->c_str());
  std::fprintf(stderr, "token '%s' (%s) added to %s; the line above is shown only now\n",
               entry.name.c_str(), auth::RoleName(entry.role), file.c_str());
  return 0;
}

}  // namespace democap::rpc
