// A real PostgreSQL server for tests (issue 18 item 2): initdb into a temporary folder, the
// server on a free loopback port (and its Unix socket in that folder), run as a non-root user
// (the package's `postgres` through runuser when the test runs as root, as CI does), stopped
// and removed at the end. Password authentication (scram-sha-256) over TCP, so that a wrong
// password is testable.
#pragma once

#include <memory>
#include <string>

namespace democap::testing {

class PgServer {
 public:
  // The server shared by every test of the process, started on first use and stopped at exit;
  // nullptr when the PostgreSQL binaries are not installed (*why says so: skip the test). A
  // server that is installed but fails to start is a test failure (*why has its log).
  static PgServer* Shared(std::string* why);

  ~PgServer();
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  // A new, empty database; its postgresql:// URL (user, password, 127.0.0.1, port).
  std::string NewDatabase();

  // Restarts the server (pg_ctl restart -m fast): every connection to it breaks.
  bool Restart();
  // Stops the server (pg_ctl stop -m fast) and starts it again on the same port: an archive
  // that is down, then back (tests/e2e/archive_sync_test.cc).
  bool Stop();
  bool Resume();

  int port() const { return port_; }
  const std::string& user() const { return user_; }
  const std::string& password() const { return password_; }
  // postgresql://user:password@127.0.0.1:port/<name>
  std::string Url(const std::string& database) const;

 private:
  PgServer() = default;
  bool Start(std::string* why);

  std::string bin_, dir_, run_as_;
  std::string options_;  // pg_ctl -o of the start, for Resume
  std::string user_ = "democap", password_ = "democap-test";
  int port_ = 0;
  int databases_ = 0;
  bool started_ = false;
};

// The URL of a new database on the shared server, or "" with a skip message in *why.
std::string NewPgDatabase(std::string* why);

}  // namespace democap::testing
