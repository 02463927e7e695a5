// democap-test-pg: the tests' PostgreSQL (pg_server.h) for tests that are not C++ (tests/python)
// and for scripts (tests/pg/list_archive_bench.cc's commands). Starts the server, prints one
// postgresql:// URL a line for N new empty databases (default 1), then waits until its stdin
// closes and stops the server (and removes its folder). Exit 77 with the reason on stdout when
// the PostgreSQL binaries are not installed (skip), 1 when the server would not start.
//
//   democap-test-pg [N] < /dev/tty
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "tests/pg/pg_server.h"

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 1;
  if (argc > 2 || n < 1 || n > 100) {
    std::fprintf(stderr, "usage: democap-test-pg [N in 1..100] (stops when stdin closes)\n");
    return 2;
  }
  std::string why;
  auto* server = democap::testing::PgServer::Shared(&why);
  if (!server) {
    std::printf("%s\n", why.c_str());
    return why.starts_with("SKIP") ? 77 : 1;
  }
  for (int i = 0; i < n; ++i) {
    const std::string url = server->NewDatabase();
    if (url.empty()) return 1;
    std::printf("%s\n", url.c_str());
  }
  std::fflush(stdout);
  char buf[256];
  while (read(0, buf, sizeof buf) > 0) {
  }
  return 0;  // the shared server stops at exit
}
