#include "clients/cli/cli_common.h"

#include <cstdio>
#include <cstdlib>
#include <ctime>

#include "clients/common/grpc_client.h"
#include "server/common/proto_json.h"

namespace democap::cli {

void AddServerFlag(Flags* flags) {
  const char* env = std::getenv("DEMOCAP_SERVER");
  flags->Add("server", "ADDR", env != nullptr && *env != '\0' ? env : kDefaultServer,
             "democap-server address (host:port; default $DEMOCAP_SERVER, else 127.0.0.1:50551)");
  flags->Add("json", "", "", "machine-readable JSON output");
  const auto env_or = [](const char* name) {
    const char* v = std::getenv(name);
    return std::string(v != nullptr ? v : "");
  };
  flags->Add("token", "TOKEN", env_or("DEMOCAP_TOKEN"),
             "token for a server with --tokens (default $DEMOCAP_TOKEN; needs --tls-ca)");
  flags->Add("tls-ca", "FILE", env_or("DEMOCAP_TLS_CA"),
             "connect with TLS, trusting this PEM CA (default $DEMOCAP_TLS_CA)");
  flags->Add("tls-cert", "FILE", env_or("DEMOCAP_TLS_CERT"),
             "PEM client certificate for mutual TLS (default $DEMOCAP_TLS_CERT)");
  flags->Add("tls-key", "FILE", env_or("DEMOCAP_TLS_KEY"),
             "PEM key of --tls-cert (default $DEMOCAP_TLS_KEY)");
}

std::shared_ptr<grpc::Channel> Connect(const Flags& flags) {
  client::ChannelOptions options;
  const std::string error =
      client::LoadSecurity(flags.Get("tls-ca"), flags.Get("tls-cert"), flags.Get("tls-key"),
                           flags.Get("token"), &options);
  if (!error.empty()) {
    // A usage error every command shares; reported before any call.
    std::fprintf(stderr, "democap: %s\n", error.c_str());
    std::exit(kExitUsage);
  }
  return client::OpenChannel(flags.Get("server"), options);
}

int Fail(const std::string& command, const std::string& message) {
  std::fprintf(stderr, "democap %s: %s\n", command.c_str(), message.c_str());
  return kExitFailed;
}

int FailRpc(const std::string& command, const grpc::Status& status, const Flags& flags) {
  std::string msg = status.error_message();
  if (status.error_code() == grpc::StatusCode::UNAVAILABLE)
    msg = "cannot reach democap-server at " + flags.Get("server") + " (" + msg + ")";
  return Fail(command, client::GrpcCodeName(status.error_code()) + ": " + msg);
}

int ParseOrExit(const std::string& command, Flags* flags, int argc, char** argv, int first) {
  if (auto s = flags->Parse(argc, argv, first); !s.ok()) {
    std::fprintf(stderr, "democap %s: %s\n", command.c_str(), s.message().c_str());
    return kExitUsage;
  }
  if (flags->help_requested()) {
    std::fputs(flags->Help().c_str(), stdout);
    return kExitOk;
  }
  return -1;
}

std::string ToJson(const google::protobuf::Message& m, bool multiline) {
  auto json = MessageToJson(m, {.multiline = multiline});
  if (!json.ok()) {
    std::fprintf(stderr, "democap: %s\n", json.status().message().c_str());
    return "";
  }
  return std::move(json).value();
}

std::string FormatTime(int64_t unix_us) {
  if (unix_us == 0) return "-";
  std::time_t t = unix_us / 1'000'000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Result<int64_t> ParseDate(const std::string& v) {
  std::tm tm{};
  const char* end = strptime(v.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (!end || *end) {
    tm = {};
    end = strptime(v.c_str(), "%Y-%m-%d", &tm);
  }
  if (!end || *end)
    return InvalidArgument("'" + v + "' is not a date (YYYY-MM-DD[THH:MM:SS], UTC)");
  return static_cast<int64_t>(timegm(&tm)) * 1'000'000;
}

}  // namespace democap::cli
