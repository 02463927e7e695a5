#include "storage/schema.h"

#include <string_view>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/sqlite.h"
#include "tests/storage/test_util.h"

namespace democap::storage::internal {
namespace {

using ::testing::HasSubstr;
using testing::QueryText;
using testing::TempDir;

class MigrateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto conn = OpenConnection(path_, /*create=*/true);
    ASSERT_TRUE(conn.ok()) << conn.status().ToString();
    db_ = std::move(conn).value();
  }

  int Version() {
    auto v = ReadSchemaVersion(db_.get());
    EXPECT_TRUE(v.ok()) << v.status().ToString();
    return v.ok() ? *v : -1;
  }

  bool HasTable(const std::string& name) {
    return QueryText(path_, "SELECT count(*) FROM sqlite_schema WHERE name = '" + name + "'") ==
           "1";
  }

  TempDir dir_;
  const std::string path_ = dir_.File("m.db");
  Connection db_;
};

TEST_F(MigrateTest, FreshFileHasVersionZeroThenTheLatest) {
  EXPECT_EQ(Version(), 0);
  ASSERT_TRUE(Migrate(db_.get(), Migrations()).ok());
  EXPECT_EQ(Version(), SchemaVersion());
  EXPECT_GE(SchemaVersion(), 1);
  ASSERT_TRUE(Migrate(db_.get(), Migrations()).ok());  // nothing left to do
  EXPECT_EQ(Version(), SchemaVersion());
}

TEST_F(MigrateTest, RunsOnlyTheMissingSteps) {
  const std::vector<std::string_view> v1 = {"CREATE TABLE a (x)"};
  const std::vector<std::string_view> v2 = {"CREATE TABLE a (x)", "CREATE TABLE b (x)"};
  ASSERT_TRUE(Migrate(db_.get(), v1).ok());
  EXPECT_EQ(Version(), 1);
  // Re-running step 1 would fail: table a already exists.
  Status status = Migrate(db_.get(), v2);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(Version(), 2);
  EXPECT_TRUE(HasTable("b"));
}

TEST_F(MigrateTest, FailedStepLeavesThePreviousVersionIntact) {
  const std::vector<std::string_view> broken = {
      "CREATE TABLE a (x)", "CREATE TABLE b (x); INSERT INTO a VALUES (1); CREATE TABLE a (y)"};
  Status status = Migrate(db_.get(), broken);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("schema version 2"));
  EXPECT_THAT(status.message(), HasSubstr("already exists"));
  EXPECT_THAT(status.message(), HasSubstr(path_));
  EXPECT_EQ(Version(), 1);
  EXPECT_TRUE(HasTable("a"));
  EXPECT_FALSE(HasTable("b"));                                 // rolled back with the step
  EXPECT_EQ(QueryText(path_, "SELECT count(*) FROM a"), "0");  // so was its insert

  const std::vector<std::string_view> fixed = {"CREATE TABLE a (x)", "CREATE TABLE b (x)"};
  ASSERT_TRUE(Migrate(db_.get(), fixed).ok());
  EXPECT_EQ(Version(), 2);
}

TEST_F(MigrateTest, RefusesADatabaseNewerThanTheSteps) {
  const std::vector<std::string_view> v2 = {"CREATE TABLE a (x)", "CREATE TABLE b (x)"};
  ASSERT_TRUE(Migrate(db_.get(), v2).ok());
  Status status = Migrate(db_.get(), std::span(v2).first(1));
  EXPECT_EQ(status.code(), Code::kFailedPrecondition);
  EXPECT_THAT(status.message(), HasSubstr("schema version 2 is newer than this build's 1"));
  EXPECT_EQ(Version(), 2);
}

TEST(SessionStatusText, RoundTripsAndMatchesTheCheckConstraint) {
  for (SessionStatus s : {SessionStatus::kLive, SessionStatus::kEnded, SessionStatus::kInterrupted,
                          SessionStatus::kFailed}) {
    SessionStatus parsed{};
    ASSERT_TRUE(ParseStatusText(StatusText(s), &parsed));
    EXPECT_EQ(parsed, s);
    EXPECT_THAT(std::string(Migrations()[0]), HasSubstr(std::string("'") + StatusText(s) + "'"));
  }
  SessionStatus parsed{};
  EXPECT_FALSE(ParseStatusText("paused", &parsed));
  EXPECT_EQ(StatusText(static_cast<SessionStatus>(0)), nullptr);
}

}  // namespace
}  // namespace democap::storage::internal
