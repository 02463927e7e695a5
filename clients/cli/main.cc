// democap: the one client of democap-server, with subcommands.
#include <cstdio>
#include <cstring>
#include <string>

#include "clients/cli/cli_common.h"

namespace {

constexpr char kUsage[] =
    "usage: democap <command> [options]\n"
    "\n"
    "commands:\n"
    "  session new|list|show|end   create, list, inspect and end capture sessions\n"
    "  track                       stream a hand source (Leap JSON, synthetic hands) into a "
    "session\n"
    "  record --assembly NAME      create a session, stream a source into it, end it\n"
    "  view                        watch a live session in the terminal\n"
    "  export csv ID -o FILE       write a stored session as the seed's CSV record\n"
    "  export hdf5 ID... -o FILE   write stored sessions as one robomimic HDF5 dataset\n"
    "  resim ID                    re-simulate a stored session into a new one\n"
    "  assembly list|show|graph    the catalog's assemblies and their And/Or graphs\n"
    "  plan ID -o FILE             the robot-independent assembly plan of a stored session\n"
    "  workcell list|show          the server's workcells: robots, limits, controller tables\n"
    "  robot compile ID --workcell NAME -o DIR\n"
    "                              a robot program (json, csv, krl, urscript) from a stored "
    "session\n"
    "\n"
    "Every command takes --server ADDR (default 127.0.0.1:50551) and --help.\n"
    "Exit status: 0 ok, 1 the operation failed (reason on stderr), 2 bad usage.\n";

}  // namespace

int main(int argc, char** argv) {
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
  std::fprintf(stderr, "democap: unknown command '%s' (see democap --help)\n", cmd.c_str());
  return democap::cli::kExitUsage;
}
