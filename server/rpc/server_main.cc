// democap-server: the capture server. Flags (or a config file of the same
// names) choose where it listens, its database and its catalog.
#include <signal.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "democap/v1/session.pb.h"
#include "server/common/flags.h"
#include "server/common/input_text.h"
#include "server/rpc/capture_server.h"
#include "storage/sync.h"

namespace democap::rpc {
int RunTokenCommand(int argc, char** argv);  // token_cmd.cc
}

int main(int argc, char** argv) {
  if (argc >= 2 && !std::strcmp(argv[1], "token")) return democap::rpc::RunTokenCommand(argc, argv);
  if (argc == 2 && !std::strcmp(argv[1], "--version")) {
    std::printf("democap-server %s (proto package %s)\n", DEMOCAP_VERSION,
                democap::v1::Session::descriptor()->file()->package().c_str());
    return 0;
  }
  democap::Flags flags(
      "democap-server [options]",
      "The democap capture server: ticks sessions at 50 Hz, takes hand streams\n"
      "from trackers, serves live state to viewers and stores every frame in SQLite.\n"
      "democap-server token add NAME --role ROLE: make a token (see token --help).");
  flags.Add("listen", "ADDR", democap::rpc::kDefaultListen,
            "gRPC address to listen on (host:port)");
  flags.Add("db", "PATH|URL", "democap.db",
            "SQLite database file (created if missing), or a PostgreSQL database as "
            "postgresql://user:password@host:port/dbname (docs/storage.md)");
  flags.Add("archive", "URL", "",
            "push finished sessions of the SQLite --db to this PostgreSQL archive "
            "(postgresql://...) in a background thread, retried with back-off while it is down "
            "(docs/storage.md \"Sync\"); '' for none");
  flags.Add("read-only", "", "",
            "open the postgresql:// --db read-only (an archive's read replica, or a role with "
            "only SELECT): serve queries and exports; no migration, nothing marked "
            "interrupted, no audit rows; CreateSession and every other write are "
            "FAILED_PRECONDITION");
  flags.Add("station", "NAME", "", "this station's name in the --archive (default: the host name)");
  flags.Add("catalog", "DIR", "server/catalog",
            "folder of assembly folders; if the default is missing, the installed one, "
            "<binary's dir>/../share/democap/catalog ('' for none)");
  flags.Add("workcells", "DIR", "server/workcells",
            "folder of workcell folders (robot programs); if the default is missing, the "
            "installed one, <binary's dir>/../share/democap/workcells ('' for none)");
  flags.Add("log-level", "LEVEL", "info", "trace, debug, info, warn, error or off");
  flags.Add("tick-threads", "N", "2", "threads that run the sessions' ticks");
  flags.Add("hand-timeout-ms", "MS", "250", "a tracker silent this long loses its hands");
  flags.Add("max-sessions", "N", "64",
            "live sessions at once (0: no cap); past it RESOURCE_EXHAUSTED");
  flags.Add("tick-budget", "FRACTION", "0.8",
            "share of min(--tick-threads, cores) x 20 ms of CPU the live sessions' ticks may use "
            "(each its measured tick CPU p99; 0: no budget); a session that would pass it is "
            "refused (RESOURCE_EXHAUSTED), and the health service democap.v1.Admission is "
            "NOT_SERVING while a physics session would");
  flags.Add("max-viewers-per-session", "N", "32",
            "Subscribe calls at once per live session (0: no cap); past it RESOURCE_EXHAUSTED");
  flags.Add("max-streams-per-peer", "N", "256",
            "StreamHands calls at once per token, or per client address without tokens (0: no "
            "cap)");
  flags.Add("max-archive-reads", "N", "4",
            "GetFrames, GetFrameArrays, ExportCsv and ExportHdf5 calls at once (0: no cap)");
  flags.Add("tls-cert", "FILE", "", "PEM certificate (chain) of the server: serve TLS");
  flags.Add("tls-key", "FILE", "", "PEM private key of --tls-cert");
  flags.Add("tls-client-ca", "FILE", "",
            "PEM CA: clients must present a certificate it signed (mutual TLS)");
  flags.Add("tokens", "FILE", "",
            "tokens file (democap-server token add): every call needs a token whose role "
            "allows it; needs TLS");
  flags.Add("health", "on|off", "on", "the gRPC health service (no token needed)");
  flags.Add("reflection", "auto|on|off", "auto",
            "gRPC server reflection; auto: on without --tokens, off with (then 'on' needs "
            "role viewer)");
  flags.Add("insecure-remote", "", "",
            "allow listening off loopback without TLS and tokens (loud warning)");
  flags.Add("config", "FILE", "", "read options from FILE ('name = value' lines); flags win");
  if (auto s = flags.Parse(argc, argv); !s.ok()) {
    std::fprintf(stderr, "democap-server: %s\n", s.message().c_str());
    return 2;
  }
  if (flags.help_requested()) {
    std::fputs(flags.Help().c_str(), stdout);
    return 0;
  }
  if (!flags.positionals().empty()) {
    std::fprintf(stderr, "democap-server: unexpected argument '%s' (see --help)\n",
                 flags.positionals()[0].c_str());
    return 2;
  }
  if (!flags.Get("config").empty()) {
    if (auto s = flags.LoadConfigFile(flags.Get("config")); !s.ok()) {
      std::fprintf(stderr, "democap-server: %s\n", s.message().c_str());
      return 2;
    }
  }
  auto level = spdlog::level::from_str(flags.Get("log-level"));
  if (level == spdlog::level::off && flags.Get("log-level") != "off") {
    std::fprintf(stderr, "democap-server: --log-level: unknown level '%s'\n",
                 flags.Get("log-level").c_str());
    return 2;
  }
  spdlog::set_level(level);

  democap::rpc::ServerConfig config;
  config.listen = flags.Get("listen");
  config.db_path = flags.Get("db");
  config.catalog_dir = flags.Get("catalog");
  if (!flags.IsSet("catalog") && !std::filesystem::is_directory(config.catalog_dir)) {
    // An installed server (cmake --install) finds its catalog beside it.
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    const auto installed =
        (exe.parent_path() / ".." / "share" / "democap" / "catalog").lexically_normal();
    if (!ec && std::filesystem::is_directory(installed)) {
      config.catalog_dir = installed.string();
    } else {
      SPDLOG_INFO("no catalog folder '{}' here nor '{}': built-in assemblies only",
                  config.catalog_dir, installed.string());
      config.catalog_dir.clear();
    }
  }
  if (!config.catalog_dir.empty()) SPDLOG_INFO("catalog {}", config.catalog_dir);
  config.workcells_dir = flags.Get("workcells");
  if (!flags.IsSet("workcells") && !std::filesystem::is_directory(config.workcells_dir)) {
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    const auto installed =
        (exe.parent_path() / ".." / "share" / "democap" / "workcells").lexically_normal();
    if (!ec && std::filesystem::is_directory(installed)) {
      config.workcells_dir = installed.string();
    } else {
      SPDLOG_INFO("no workcells folder '{}' here nor '{}': no workcells", config.workcells_dir,
                  installed.string());
      config.workcells_dir.clear();
    }
  }
  if (!config.workcells_dir.empty()) SPDLOG_INFO("workcells {}", config.workcells_dir);
  config.insecure_remote = flags.GetBool("insecure-remote");
  config.tls_cert = flags.Get("tls-cert");
  config.tls_key = flags.Get("tls-key");
  config.tls_client_ca = flags.Get("tls-client-ca");
  config.tokens_file = flags.Get("tokens");
  const std::string health = flags.Get("health"), reflection = flags.Get("reflection");
  if ((health != "on" && health != "off") ||
      (reflection != "auto" && reflection != "on" && reflection != "off")) {
    std::fprintf(stderr, "democap-server: %s\n",
                 health != "on" && health != "off" ? "--health: must be on or off"
                                                   : "--reflection: must be auto, on or off");
    return 2;
  }
  config.health = health == "on";
  using Reflection = democap::rpc::ServerConfig::Reflection;
  config.reflection = reflection == "on"    ? Reflection::kOn
                      : reflection == "off" ? Reflection::kOff
                                            : Reflection::kAuto;
  auto threads = flags.GetInt("tick-threads");
  auto timeout = flags.GetInt("hand-timeout-ms");
  for (const auto* r : {&threads, &timeout})
    if (!r->ok()) {
      std::fprintf(stderr, "democap-server: %s\n", r->status().message().c_str());
      return 2;
    }
  if (*threads < 1 || *threads > 64 || *timeout < 20 || *timeout > 60000) {
    std::fprintf(stderr, "democap-server: %s\n",
                 *threads < 1 || *threads > 64 ? "--tick-threads: must be 1..64"
                                               : "--hand-timeout-ms: must be 20..60000");
    return 2;
  }
  config.tick_threads = static_cast<int>(*threads);
  config.session.hand_timeout_us = *timeout * 1000;
  auto max_sessions = flags.GetInt("max-sessions");
  auto budget = flags.GetDouble("tick-budget");
  if (!max_sessions.ok() || !budget.ok()) {
    std::fprintf(stderr, "democap-server: %s\n",
                 (!max_sessions.ok() ? max_sessions.status() : budget.status()).message().c_str());
    return 2;
  }
  if (*max_sessions < 0 || *max_sessions > 100000 || !(*budget >= 0 && *budget <= 1)) {
    std::fprintf(stderr, "democap-server: %s\n",
                 *max_sessions < 0 || *max_sessions > 100000
                     ? "--max-sessions: must be 0..100000"
                     : "--tick-budget: must be in [0, 1] (0: no budget)");
    return 2;
  }
  for (auto [flag, out] :
       {std::pair{"max-viewers-per-session", &config.limits.max_viewers_per_session},
        std::pair{"max-streams-per-peer", &config.limits.max_streams_per_peer},
        std::pair{"max-archive-reads", &config.limits.max_archive_reads}}) {
    auto v = flags.GetInt(flag);
    if (!v.ok() || *v < 0 || *v > 100000) {
      std::fprintf(stderr, "democap-server: --%s: must be an integer in 0..100000\n", flag);
      return 2;
    }
    *out = static_cast<int>(*v);
  }
  democap::storage::SyncOptions sync_options;
  const std::string archive = flags.Get("archive");
  if (!archive.empty()) {
    sync_options.station =
        flags.IsSet("station") ? flags.Get("station") : democap::storage::DefaultStationName();
    const democap::Status station = sync_options.station.empty()
                                        ? democap::InvalidArgument("--station: empty")
                                        : democap::CheckText(sync_options.station, "--station");
    const char* bad = !democap::storage::IsPostgresUrl(archive)
                          ? "--archive: expected a postgresql:// URL"
                      : democap::storage::IsPostgresUrl(config.db_path)
                          ? "--archive: needs an SQLite --db (a station's file)"
                      : !station.ok() ? station.message().c_str()
                                      : nullptr;
    if (bad) {
      std::fprintf(stderr, "democap-server: %s\n", bad);
      return 2;
    }
  }
  config.storage.read_only = flags.GetBool("read-only");
  if (config.storage.read_only &&
      (!democap::storage::IsPostgresUrl(config.db_path) || !archive.empty())) {
    std::fprintf(stderr, "democap-server: %s\n",
                 !archive.empty() ? "--read-only: a read-only server cannot push to an --archive"
                                  : "--read-only: needs a postgresql:// --db (an archive)");
    return 2;
  }
  config.session.max_sessions = static_cast<int>(*max_sessions);
  config.session.tick_budget_fraction = *budget;

  // Signals go to one thread: SIGINT/SIGTERM shut the server down cleanly,
  // SIGHUP reads the tokens file again (docs/security.md).
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  auto server = democap::rpc::CaptureServer::Start(config);
  if (!server.ok()) {
    std::fprintf(stderr, "democap-server: %s\n", server.status().message().c_str());
    return 1;
  }
  // Its own connections to the file: never in the way of the tick (storage/sync.h).
  std::unique_ptr<democap::storage::ArchiveSyncer> syncer;
  if (!archive.empty()) {
    syncer =
        std::make_unique<democap::storage::ArchiveSyncer>(config.db_path, archive, sync_options,
                                                          /*interval_ms=*/5000);
  }
  std::thread signals([&] {
    int sig = 0;
    while (sigwait(&set, &sig) == 0 && sig == SIGHUP)
      if (auto st = (*server)->ReloadTokens(); !st.ok())
        SPDLOG_ERROR("SIGHUP: tokens not reloaded: {}", st.message());
    SPDLOG_INFO("signal {}: shutting down", sig);
    (*server)->Shutdown();
  });
  (*server)->Wait();
  signals.join();
  syncer.reset();
  return 0;
}
