#include "tests/pg/pg_server.h"

#include <arpa/inet.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

namespace democap::testing {
namespace {

namespace fs = std::filesystem;

// The newest /usr/lib/postgresql/<version>/bin holding initdb (Debian's layout), or PATH's.
std::string FindBin() {
  std::string best;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    if (fs::exists(e.path() / "bin" / "initdb") && e.path().string() > best)
      best = e.path().string();
  }
  if (!best.empty()) return best + "/bin";
  if (std::system("command -v initdb >/dev/null 2>&1") == 0) return "";  // on PATH
  return "-";
}

// Runs argv (as `run_as` when not empty), output appended to `log`; its exit status.
int Run(const std::vector<std::string>& args, const std::string& run_as, const std::string& log) {
  std::vector<std::string> argv;
  if (!run_as.empty()) argv = {"runuser", "-u", run_as, "--"};
  argv.insert(argv.end(), args.begin(), args.end());
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* out = std::fopen(log.c_str(), "a");
    if (out) {
      dup2(fileno(out), 1);
      dup2(fileno(out), 2);
    }
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    execvp(c[0], c.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

PgServer* PgServer::Shared(std::string* why) {
  static std::unique_ptr<PgServer> server;
  static std::string reason;
  static std::once_flag once;
  std::call_once(once, [] {
    std::unique_ptr<PgServer> s(new PgServer());
    if (s->Start(&reason)) server = std::move(s);
  });
  *why = reason;
  return server.get();
}

bool PgServer::Start(std::string* why) {
  bin_ = FindBin();
  if (bin_ == "-") {
    *why =
        "SKIP: PostgreSQL server binaries not installed (initdb not found; "
        "apt-get install postgresql)";
    return false;
  }
  const std::string prefix = bin_.empty() ? "" : bin_ + "/";
  if (geteuid() == 0) {
    // initdb and postgres refuse to run as root.
    if (!getpwnam("postgres")) {
      *why = "FAIL: running as root and there is no `postgres` user to run the server";
      return false;
    }
    run_as_ = "postgres";
  }
  std::string pattern = fs::temp_directory_path() / "democap_pg_XXXXXX";
  if (!mkdtemp(pattern.data())) {
    *why = "FAIL: mkdtemp " + pattern;
    return false;
  }
  dir_ = pattern;
  const std::string log = dir_ + "/setup.log";
  if (!run_as_.empty()) {
    const passwd* pw = getpwnam(run_as_.c_str());
    if (chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0) {
      *why = "FAIL: chown " + dir_;
      return false;
    }
  }
  const std::string pwfile = dir_ + "/pw";
  std::ofstream(pwfile) << password_ << "\n";
  if (!run_as_.empty()) {
    const passwd* pw = getpwnam(run_as_.c_str());
    (void)chown(pwfile.c_str(), pw->pw_uid, pw->pw_gid);
    (void)chown(log.c_str(), pw->pw_uid, pw->pw_gid);
  }
  // initdb takes seconds (its bootstrap), and ctest runs each test case in a process of its
  // own: the cluster is made once into a template beside the temporary folders (a cache, like
  // ccache's, keyed by server version and password) and copied (~0.2 s) for each server.
  const std::string version = fs::path(bin_).parent_path().filename().string();
  const std::string tmpl = fs::temp_directory_path() /
                           ("democap_pg_template_" + version + "_" + run_as_ + "_" + password_);
  if (!fs::exists(tmpl + "/PG_VERSION")) {
    const std::string fresh = dir_ + "/template";
    if (Run({prefix + "initdb", "-D", fresh, "-U", user_, "--pwfile=" + pwfile,
             "--auth-host=scram-sha-256", "--auth-local=trust", "-E", "UTF8", "--no-sync"},
            run_as_, log) != 0) {
      *why = "FAIL: initdb failed:\n" + ReadFile(log);
      return false;
    }
    // Atomic: a process that lost the race keeps the winner's template and drops its own.
    std::error_code ec;
    fs::rename(fresh, tmpl, ec);
    fs::remove_all(fresh, ec);
  }
  if (Run({"cp", "-a", tmpl, dir_ + "/data"}, run_as_, log) != 0) {
    *why = "FAIL: copy of " + tmpl + " failed:\n" + ReadFile(log);
    return false;
  }
  for (int attempt = 0; attempt < 3 && !started_; ++attempt) {
    port_ = FreePort();
    // fsync off: what the tests crash is democap-server, never this server.
    const std::string options = "-p " + std::to_string(port_) + " -k " + dir_ +
                                " -c listen_addresses=127.0.0.1 -c fsync=off "
                                "-c synchronous_commit=off -c full_page_writes=off";
    options_ = options;
    started_ = Run({prefix + "pg_ctl", "-D", dir_ + "/data", "-o", options, "-l",
                    dir_ + "/server.log", "-w", "-t", "30", "start"},
                   run_as_, log) == 0;
  }
  if (!started_) {
    *why = "FAIL: pg_ctl start failed:\n" + ReadFile(log) + ReadFile(dir_ + "/server.log");
    return false;
  }
  return true;
}

PgServer::~PgServer() {
  if (started_) {
    const std::string prefix = bin_.empty() ? "" : bin_ + "/";
    Run({prefix + "pg_ctl", "-D", dir_ + "/data", "-m", "immediate", "-w", "stop"}, run_as_,
        "/dev/null");
  }
  std::error_code ec;
  if (!dir_.empty()) fs::remove_all(dir_, ec);
}

bool PgServer::Restart() {
  const std::string prefix = bin_.empty() ? "" : bin_ + "/";
  return Run({prefix + "pg_ctl", "-D", dir_ + "/data", "-m", "fast", "-w", "-t", "30", "restart"},
             run_as_, dir_ + "/setup.log") == 0;
}

bool PgServer::Stop() {
  const std::string prefix = bin_.empty() ? "" : bin_ + "/";
  return Run({prefix + "pg_ctl", "-D", dir_ + "/data", "-m", "fast", "-w", "-t", "30", "stop"},
             run_as_, dir_ + "/setup.log") == 0;
}

bool PgServer::Resume() {
  const std::string prefix = bin_.empty() ? "" : bin_ + "/";
  return Run({prefix + "pg_ctl", "-D", dir_ + "/data", "-o", options_, "-l", dir_ + "/server.log",
              "-w", "-t", "30", "start"},
             run_as_, dir_ + "/setup.log") == 0;
}

std::string PgServer::Url(const std::string& database) const {
  return "postgresql://" + user_ + ":" + password_ + "@127.0.0.1:" + std::to_string(port_) + "/" +
         database;
}

std::string PgServer::NewDatabase() {
  static std::mutex mu;
  std::lock_guard lock(mu);
  const std::string name = "t" + std::to_string(getpid()) + "_" + std::to_string(++databases_);
  PGconn* conn = PQconnectdb(Url("postgres").c_str());
  std::string error;
  if (PQstatus(conn) != CONNECTION_OK) {
    error = PQerrorMessage(conn);
  } else {
    PGresult* r = PQexec(conn, ("CREATE DATABASE " + name).c_str());
    if (PQresultStatus(r) != PGRES_COMMAND_OK) error = PQresultErrorMessage(r);
    PQclear(r);
  }
  PQfinish(conn);
  if (!error.empty()) {
    std::fprintf(stderr, "PgServer: CREATE DATABASE %s: %s\n", name.c_str(), error.c_str());
    return "";
  }
  return Url(name);
}

std::string NewPgDatabase(std::string* why) {
  PgServer* server = PgServer::Shared(why);
  return server ? server->NewDatabase() : "";
}

}  // namespace democap::testing
