// democap view: the live state of a session in the terminal.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>

#include "clients/cli/cli_common.h"
#include "clients/common/grpc_client.h"
#include "clients/web/web_bridge.h"
#include "democap/v1/viewer.grpc.pb.h"

namespace democap::cli {
namespace {

std::string KindName(democap::v1::EventKind k) {
  std::string n = democap::v1::EventKind_Name(k).substr(std::string("EVENT_KIND_").size());
  for (auto& c : n) c = static_cast<char>(std::tolower(c));
  return n;
}

// `democap view --web [ADDR]`: serves the browser viewer until SIGINT/SIGTERM;
// SIGHUP reloads --web-tokens.
int RunWeb(const Flags& f) {
  std::string addr = f.positionals().empty() ? "127.0.0.1" : f.positionals()[0];
  if (f.positionals().size() > 1)
    return Fail("view", "--web takes one address, got more"), kExitUsage;
  web::WebBridgeConfig config;
  config.capture_server = f.Get("server");
  config.port = web::kDefaultPort;
  // HOST, HOST:PORT, [V6]:PORT or :PORT
  std::string host = addr;
  if (const size_t colon = addr.rfind(':');
      colon != std::string::npos &&
      (addr.find(':') == colon || (addr[0] == '[' && addr[colon - 1] == ']'))) {
    host = addr.substr(0, colon);
    char* end = nullptr;
    const long port = std::strtol(addr.c_str() + colon + 1, &end, 10);
    if (colon + 1 == addr.size() || *end || port < 0 || port > 65535)
      return Fail("view", "--web: '" + addr + "': port must be an integer in 0..65535"), kExitUsage;
    config.port = static_cast<int>(port);
  }
  if (host.size() > 1 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  config.host = host.empty() ? "127.0.0.1" : host;
  // Towards the capture server: the flags every command has (docs/security.md).
  if (const std::string error = client::LoadSecurity(
          f.Get("tls-ca"), f.Get("tls-cert"), f.Get("tls-key"), f.Get("token"), &config.channel);
      !error.empty())
    return Fail("view", error), kExitUsage;
  // Towards the page: HTTPS/WSS and its tokens, like the server's own rule.
  if (f.Get("web-cert").empty() != f.Get("web-key").empty())
    return Fail("view", "--web-cert and --web-key go together"), kExitUsage;
  if (!f.Get("web-cert").empty())
    for (const auto& [flag, out] : {std::pair{"--web-cert", &config.tls_cert_pem},
                                    std::pair{"--web-key", &config.tls_key_pem}})
      if (const std::string error = client::ReadPemFile(f.Get(flag + 2), flag, out); !error.empty())
        return Fail("view", error), kExitUsage;
  config.tokens_file = f.Get("web-tokens");
  if (!config.tokens_file.empty() && config.tls_cert_pem.empty())
    return Fail("view",
                "--web-tokens needs --web-cert and --web-key (a token sent over plain "
                "HTTP can be read off the wire)"),
           kExitUsage;
  const bool loopback =
      config.host == "localhost" || config.host.rfind("127.", 0) == 0 || config.host == "::1";
  if (!loopback && (config.tls_cert_pem.empty() || config.tokens_file.empty()) &&
      !f.GetBool("insecure-remote"))
    return Fail("view", "--web: '" + config.host +
                            "' is not loopback: serving the viewer there needs TLS and tokens "
                            "(--web-cert, --web-key, --web-tokens; docs/web-viewer.md); pass "
                            "--insecure-remote to let anyone on the network read every session"),
           kExitUsage;
  if (!loopback && (config.tls_cert_pem.empty() || config.tokens_file.empty()))
    std::fprintf(stderr,
                 "democap view: *** --insecure-remote: serving %s without TLS or tokens; anyone "
                 "who reaches the port may read every session ***\n",
                 config.host.c_str());
  if (f.IsSet("web-root")) {
    config.web_root = f.Get("web-root");
  } else {
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    std::string looked;
    for (const auto& dir : web::WebRootCandidates(exe.string())) {
      if (std::filesystem::is_regular_file(std::filesystem::path(dir) / "index.html")) {
        config.web_root = dir;
        break;
      }
      looked += (looked.empty() ? "" : ", ") + dir;
    }
    if (config.web_root.empty())
      return Fail("view", "no web viewer assets next to this binary (looked in " + looked +
                              "); pass --web-root DIR");
  }
  // Block the signals before any thread starts, so sigwait() gets them: SIGINT
  // and SIGTERM stop the bridge, SIGHUP reads --web-tokens again (as
  // democap-server does its --tokens; docs/security.md).
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  auto bridge = web::WebBridge::Start(config);
  if (!bridge.ok()) return Fail("view", "--web: " + bridge.status().message());
  std::printf("web viewer at %s (capture server %s, assets %s)\n", (*bridge)->url().c_str(),
              config.capture_server.c_str(), config.web_root.c_str());
  std::fflush(stdout);
  int sig = 0;
  while (sigwait(&signals, &sig) == 0 && sig == SIGHUP) {
    if (auto n = (*bridge)->ReloadTokens(); n.ok())
      std::printf("SIGHUP: web tokens reloaded: %zu from %s\n", *n, config.tokens_file.c_str());
    else
      std::fprintf(stderr, "democap view: SIGHUP: web tokens not reloaded: %s\n",
                   n.status().message().c_str());
    std::fflush(stdout);
  }
  (*bridge)->Stop();
  return kExitOk;
}

}  // namespace

int RunView(int argc, char** argv) {
  Flags f(
      "democap view --session ID [--once] [--json] | democap view --web [ADDR] [--web-root DIR]\n"
      "  [--web-cert FILE --web-key FILE [--web-tokens FILE]]",
      "Subscribes to a live session and shows its state: tick, tick rate, hands tracked,\n"
      "parts, grasps and the last events, refreshed in place (one line a second when\n"
      "stdout is not a terminal). Ends when the session ends.\n"
      "With --web it serves the browser viewer instead (live and replay; docs/web-viewer.md)\n"
      "at http://ADDR/ (default 127.0.0.1:8087) until interrupted; with --web-cert at\n"
      "https://ADDR/, and with --web-tokens the page asks for a token (docs/web-viewer.md).\n"
      "The bridge reaches the capture server with --server, --tls-ca, --tls-cert, --tls-key\n"
      "and --token as every command does.");
  AddServerFlag(&f);
  f.Add("session", "ID", "", "live session to watch (required without --web)");
  f.Add("once", "", "", "print one state and exit");
  f.Add("decimation", "N", "1", "ask for every Nth tick only (1..50)");
  f.Add("web", "", "",
        "serve the web viewer at ADDR (HOST[:PORT], default 127.0.0.1:8087; port 0: any)");
  f.Add("web-root", "DIR", "", "the viewer's assets (default: found next to the binary)");
  f.Add("web-cert", "FILE", "",
        "serve the web viewer over HTTPS/WSS with this PEM certificate (chain); needs --web-key");
  f.Add("web-key", "FILE", "", "the PEM private key of --web-cert");
  f.Add("web-tokens", "FILE", "",
        "the server's tokens file: the page must present a token of role viewer, operator or "
        "admin (needs --web-cert)");
  f.Add("insecure-remote", "", "", "allow --web off loopback without TLS and tokens");
  if (int rc = ParseOrExit("view", &f, argc, argv, 2); rc >= 0) return rc;
  if (f.GetBool("web")) return RunWeb(f);
  if (!f.positionals().empty())
    return Fail("view", "unexpected argument '" + f.positionals()[0] + "'"), kExitUsage;
  if (f.Get("session").empty())
    return Fail("view", "--session: required (or --web for the browser viewer)"), kExitUsage;
  auto decimation = f.GetInt("decimation");
  if (!decimation.ok() || *decimation < 1 || *decimation > 50)
    return Fail("view", "--decimation: must be an integer in 1..50"), kExitUsage;
  const bool json = f.GetBool("json"), once = f.GetBool("once");
  const bool tty = isatty(STDOUT_FILENO) && !json;

  auto stub = democap::v1::ViewerService::NewStub(Connect(f));
  grpc::ClientContext ctx;
  democap::v1::SubscribeRequest req;
  req.set_session_id(f.Get("session"));
  req.set_decimation(static_cast<int32_t>(*decimation));
  auto reader = stub->Subscribe(&ctx, req);

  using Clock = std::chrono::steady_clock;
  std::deque<std::string> last_events;
  std::deque<std::pair<Clock::time_point, int64_t>> rate_window;
  auto last_print = Clock::time_point{};
  democap::v1::SceneUpdate u;
  int64_t updates = 0;
  while (reader->Read(&u)) {
    ++updates;
    const auto& fr = u.frame();
    for (const auto& e : fr.events()) {
      last_events.push_back("t" + std::to_string(e.tick()) + " " + KindName(e.kind()) +
                            (e.detail().empty() ? "" : " " + e.detail()));
      if (last_events.size() > 5) last_events.pop_front();
    }
    const auto now = Clock::now();
    rate_window.emplace_back(now, fr.tick());
    while (rate_window.size() > 2 && now - rate_window.front().first > std::chrono::seconds(1))
      rate_window.pop_front();
    double rate = 0;
    if (rate_window.size() > 1) {
      double dt =
          std::chrono::duration<double>(rate_window.back().first - rate_window.front().first)
              .count();
      if (dt > 0) rate = (rate_window.back().second - rate_window.front().second) / dt;
    }
    const bool ended = u.session_status() == democap::v1::SESSION_STATUS_ENDED;
    if (json) {
      std::printf("%s\n", ToJson(u).c_str());
      std::fflush(stdout);
      if (once) break;
      continue;
    }
    if (!once && !ended &&
        now - last_print < (tty ? std::chrono::milliseconds(100) : std::chrono::seconds(1)))
      continue;
    last_print = now;
    std::string hands;
    for (const auto& h : fr.hands()) {
      hands += (hands.empty() ? "" : "+") +
               std::string(h.hand().side() == democap::v1::HAND_SIDE_LEFT ? "left" : "right");
      // With a hand mapping: each hand's control mode (docs/hand-mapping.md).
      if (h.has_tracked())
        hands += h.mode() == democap::v1::HAND_CONTROL_MODE_VELOCITY ? "(velocity)" : "(position)";
    }
    int grasped = 0;
    for (const auto& p : fr.parts()) grasped += p.grasped_by() != democap::v1::GRASP_HOLDER_NONE;
    char line[256];
    std::snprintf(
        line, sizeof line,
        "session %s  tick %lld  t %.2f s  %.1f Hz  hands %s  parts %d (grasped %d)  dropped %lld",
        f.Get("session").c_str(), static_cast<long long>(fr.tick()), fr.time_us() / 1e6, rate,
        hands.empty() ? "none" : hands.c_str(), fr.parts_size(), grasped,
        static_cast<long long>(u.dropped_total()));
    if (tty) {
      std::printf("\033[H\033[J%s\n", line);
      for (const auto& e : last_events) std::printf("  %s\n", e.c_str());
    } else {
      std::printf("%s%s\n", line,
                  last_events.empty() ? "" : ("  last: " + last_events.back()).c_str());
    }
    std::fflush(stdout);
    if (once) break;
  }
  if (once) ctx.TryCancel();
  grpc::Status st = reader->Finish();
  if (!once && !st.ok()) return FailRpc("view", st, f);
  if (once && updates == 0 && !st.ok()) return FailRpc("view", st, f);
  if (!json && !once)
    std::printf("session %s ended after %lld updates\n", f.Get("session").c_str(),
                static_cast<long long>(updates));
  return kExitOk;
}

}  // namespace democap::cli
