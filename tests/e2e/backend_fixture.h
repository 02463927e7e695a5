// The capture e2e tests on both backends (issue 18, "Done when": the capture e2e tests pass on
// both): a ServerFixture whose server's --db is, by the test's parameter, an SQLite file in the
// test's folder ("sqlite") or a new database on the PostgreSQL of tests/pg/pg_server.h
// ("postgres": one server per test process, started on first use; the case is skipped when the
// PostgreSQL binaries are not installed). Instantiate a suite with DEMOCAP_ON_BOTH_BACKENDS:
// its cases are named Backends/Suite.Case/sqlite and Backends/Suite.Case/postgres, as the
// storage tests' are.
#pragma once

#include <string>

#include "tests/e2e/e2e_util.h"
#include "tests/pg/pg_server.h"

namespace democap::e2e {

class BackendFixture : public ServerFixture, public ::testing::WithParamInterface<const char*> {
 protected:
  void SetUp() override {
    ChooseBackend();
    if (IsSkipped() || HasFatalFailure()) return;
    ServerFixture::SetUp();
  }
  // Sets db_url_ for "postgres" (a fixture with a SetUp of its own calls it first, then returns
  // if the test was skipped or failed).
  void ChooseBackend() {
    if (std::string(GetParam()) != "postgres") return;
    std::string why;
    db_url_ = democap::testing::NewPgDatabase(&why);
    if (db_url_.empty() && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_FALSE(db_url_.empty()) << why;
  }
  bool on_postgres() const { return !db_url_.empty(); }
};

inline std::string BackendName(const ::testing::TestParamInfo<const char*>& p) { return p.param; }

}  // namespace democap::e2e

#define DEMOCAP_ON_BOTH_BACKENDS(Suite)                                              \
  INSTANTIATE_TEST_SUITE_P(Backends, Suite, ::testing::Values("sqlite", "postgres"), \
                           ::democap::e2e::BackendName)
