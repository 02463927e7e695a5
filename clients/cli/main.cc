// democap: the one client of democap-server, with subcommands.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "clients/cli/cli_common.h"
#include "democap/v1/session.pb.h"

namespace {

constexpr char kUsage[] =
    "usage: democap <command> [options]\n"
    "\n"
    "commands:\n"
    "  session new|list|show|end   create, list, inspect and end capture sessions\n"
    "  session delete ID           remove a stored session's frames (admin)\n"
    "  track                       stream a hand source (Leap JSON, synthetic hands) into a "
    "session\n"
    "  record --assembly NAME      create a session, stream a source into it, end it\n"
    "  view                        watch a live session in the terminal\n"
    "  export csv ID -o FILE       write a stored session as the seed's CSV record\n"
    "  export hdf5 ID... -o FILE   write stored sessions as one robomimic HDF5 dataset\n"
    "  resim ID                    re-simulate a stored session into a new one\n"
    "  events [--type KIND]        events across sessions (by kind, assembly, time)\n"
    "  assembly list|show|graph    the catalog's assemblies and their And/Or graphs\n"
    "  plan ID -o FILE             the robot-independent assembly plan of a stored session\n"
    "  workcell list|show          the server's workcells: robots, limits, controller tables\n"
    "  robot compile ID --workcell NAME -o DIR\n"
    "                              a robot program (json, csv, krl, urscript) from a stored "
    "session\n"
    "  audit                       who created, ended, exported, deleted which session (admin)\n"
    "  sync --db FILE --to URL     push a station's finished sessions to a PostgreSQL archive\n"
    "  server status               tick budget, live sessions' cost, tick CPU, late ticks, health\n"
    "\n"
    "Every command takes --server ADDR (default $DEMOCAP_SERVER, else 127.0.0.1:50551),\n"
    "--token TOKEN, --tls-ca FILE, --tls-cert FILE, --tls-key FILE ($DEMOCAP_TOKEN, ...:\n"
    "docs/security.md), --json and --help, before or after the command (as in git or kubectl).\n"
    "democap --version prints the version and the API's proto package.\n"
    "Exit status: 0 ok, 1 the operation failed (reason on stderr), 2 bad usage.\n";

// Global options before the command (`democap --server ADDR session list`)
// are moved to the end of argv, where every command's Flags parses them.
// Returns the new argv, or an empty one after printing a usage error.
std::vector<char*> HoistGlobalOptions(int argc, char** argv) {
  std::vector<char*> globals, rest{argv[0]};
  int i = 1;
  for (; i < argc && argv[i][0] == '-' && std::strcmp(argv[i], "--help") != 0 &&
         std::strcmp(argv[i], "-h") != 0 && std::strcmp(argv[i], "--version") != 0;
       ++i) {
    const std::string a = argv[i];
    const std::string name = a.substr(0, a.find('='));
    const bool valued = name == "--server" || name == "--token" || name == "--tls-ca" ||
                        name == "--tls-cert" || name == "--tls-key";
    if (valued && name == a) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "democap: %s: missing value\n", a.c_str());
        return {};
      }
      globals.push_back(argv[i]);
      globals.push_back(argv[++i]);
    } else if (valued || a == "--json") {
      globals.push_back(argv[i]);
    } else {
      std::fprintf(stderr,
                   "democap: unknown global option '%s' (--server ADDR, --token, --tls-ca, "
                   "--tls-cert, --tls-key, --json, --help, --version)\n",
                   argv[i]);
      return {};
    }
  }
  if (i >= argc && !globals.empty()) {
    std::fputs("democap: a command must follow the global options (see democap --help)\n", stderr);
    return {};
  }
  for (; i < argc; ++i) rest.push_back(argv[i]);
  rest.insert(rest.end(), globals.begin(), globals.end());
  rest.push_back(nullptr);
  return rest;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args = HoistGlobalOptions(argc, argv);
  if (args.empty()) return democap::cli::kExitUsage;
  argc = static_cast<int>(args.size()) - 1;
  argv = args.data();
  if (argc >= 2 && !std::strcmp(argv[1], "--version")) {
    std::printf("democap %s (proto package %s)\n", DEMOCAP_VERSION,
                democap::v1::Session::descriptor()->file()->package().c_str());
    return democap::cli::kExitOk;
  }
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? democap::cli::kExitUsage : democap::cli::kExitOk;
  }
  const std::string cmd = argv[1];
  if (cmd == "session") return democap::cli::RunSession(argc, argv);
  if (cmd == "track") return democap::cli::RunTrack(argc, argv);
  if (cmd == "record") return democap::cli::RunRecord(argc, argv);
  if (cmd == "view") return democap::cli::RunView(argc, argv);
  if (cmd == "export") return democap::cli::RunExport(argc, argv);
  if (cmd == "resim") return democap::cli::RunResim(argc, argv);
  if (cmd == "assembly") return democap::cli::RunAssembly(argc, argv);
  if (cmd == "plan") return democap::cli::RunPlan(argc, argv);
  if (cmd == "workcell") return democap::cli::RunWorkcell(argc, argv);
  if (cmd == "robot") return democap::cli::RunRobot(argc, argv);
  if (cmd == "events") return democap::cli::RunEvents(argc, argv);
  if (cmd == "audit") return democap::cli::RunAudit(argc, argv);
  if (cmd == "sync") return democap::cli::RunSync(argc, argv);
  if (cmd == "server") return democap::cli::RunServer(argc, argv);
  std::fprintf(stderr, "democap: unknown command '%s' (see democap --help)\n", cmd.c_str());
  return democap::cli::kExitUsage;
}
