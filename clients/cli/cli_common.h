// Shared plumbing of the democap subcommands: the server connection, error
// reporting (one line on stderr, non-zero exit) and output in text or JSON.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include <google/protobuf/message.h>

#include "server/common/flags.h"

namespace democap::cli {

inline constexpr char kDefaultServer[] = "127.0.0.1:50551";

// Exit codes: 0 ok, 1 the operation failed, 2 bad usage.
inline constexpr int kExitOk = 0, kExitFailed = 1, kExitUsage = 2;

void AddServerFlag(Flags* flags);
// A channel to --server (client::OpenChannel).
std::shared_ptr<grpc::Channel> Connect(const Flags& flags);

// Prints "democap <command>: <message>" on stderr; returns kExitFailed.
int Fail(const std::string& command, const std::string& message);
// For a failed RPC: names the status code and the server's message, and says
// when the server could not be reached at all.
int FailRpc(const std::string& command, const grpc::Status& status, const Flags& flags);

// Parses argv from `first`, handles --help; returns -1 to continue, else an exit code.
int ParseOrExit(const std::string& command, Flags* flags, int argc, char** argv, int first);

// The message as JSON (MessageToJson in server/common/proto_json.h): one line
// unless `multiline`. Empty, with the cause on stderr, if protobuf cannot print it.
std::string ToJson(const google::protobuf::Message& m, bool multiline = false);
std::string FormatTime(int64_t unix_us);
// YYYY-MM-DD or YYYY-MM-DDTHH:MM:SS (UTC) -> Unix microseconds; INVALID_ARGUMENT
// quoting the text otherwise (callers prefix the flag).
Result<int64_t> ParseDate(const std::string& text);

int RunSession(int argc, char** argv);
int RunTrack(int argc, char** argv);
int RunView(int argc, char** argv);
int RunExport(int argc, char** argv);
int RunExportHdf5(int argc, char** argv);  // from RunExport
int RunResim(int argc, char** argv);
int RunAssembly(int argc, char** argv);
int RunRecord(int argc, char** argv);
int RunPlan(int argc, char** argv);
int RunWorkcell(int argc, char** argv);
int RunRobot(int argc, char** argv);
int RunEvents(int argc, char** argv);
int RunAudit(int argc, char** argv);          // audit_cmd.cc
int RunSync(int argc, char** argv);           // sync_cmd.cc
int RunServer(int argc, char** argv);         // server_cmd.cc: democap server status
int RunSessionDelete(int argc, char** argv);  // audit_cmd.cc, from RunSession

// The hand-source options of `track` and `record` (--source, --speed, ...).
void AddSourceFlags(Flags* flags);
// Checks --source and its options without connecting: -1 when usable, else
// the exit code (the message printed). `record` checks before it creates a
// session, so a usage error leaves nothing behind.
int CheckSource(const std::string& command, const Flags& flags);
// Streams --source into `session` and prints a summary; returns an exit code.
int StreamSource(const std::string& command, const Flags& flags, const std::string& session);

}  // namespace democap::cli
