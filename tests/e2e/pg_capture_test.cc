// A capture into PostgreSQL (issue 18 item 2): a recording streamed into a capture server whose
// --db is a postgresql:// URL (a real PostgreSQL of tests/pg/pg_server.h); then the session as
// listed, shown and exported as CSV is byte-equal to the same stored session served from
// SQLite (copied record by record through the storage interface, so that both servers read
// identical frames).
#include "e2e_util.h"
#include "storage/database.h"
#include "tests/pg/pg_server.h"

namespace democap::e2e {
namespace {

class PgCapture : public ServerFixture {
 protected:
  void SetUp() override {
    std::string why;
    url_ = democap::testing::NewPgDatabase(&why);
    if (url_.empty() && why.starts_with("SKIP")) GTEST_SKIP() << why;
    ASSERT_FALSE(url_.empty()) << why;
    ServerFixture::SetUp();
  }
  void ConfigHook(rpc::ServerConfig* config) override {
    config->db_path = use_sqlite_ ? (dir_ / "copy.db").string() : url_;
  }

  std::string Csv(const std::string& id) {
    grpc::ClientContext ctx;
    democap::v1::ExportCsvRequest req;
    req.set_session_id(id);
    auto reader = archive_->ExportCsv(&ctx, req);
    std::string csv;
    democap::v1::CsvChunk c;
    while (reader->Read(&c)) csv += c.data();
    auto st = reader->Finish();
    EXPECT_TRUE(st.ok()) << st.error_message();
    return csv;
  }
  democap::v1::Session Show(const std::string& id) {
    democap::v1::GetSessionRequest req;
    req.set_id(id);
    democap::v1::Session s;
    grpc::ClientContext ctx;
    auto st = sessions_->GetSession(&ctx, req, &s);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return s;
  }
  std::string List() {
    democap::v1::ListSessionsRequest req;
    democap::v1::ListSessionsResponse resp;
    grpc::ClientContext ctx;
    auto st = sessions_->ListSessions(&ctx, req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    std::string out;
    for (const auto& s : resp.sessions()) out += s.SerializeAsString();  // not the capacity
    return out;
  }

  std::string url_;
  bool use_sqlite_ = false;
};

// Copies session `id` of `from` into the empty `to`, record by record.
void CopySession(storage::Database& from, storage::Database& to, int64_t id) {
  auto s = from.GetSession(id);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  auto copy = to.CreateSession({.assembly = s->assembly,
                                .name = s->name,
                                .operator_name = s->operator_name,
                                .created_us = s->created_us,
                                .settings = s->settings,
                                .resimulated_from = s->resimulated_from,
                                .robot_run_of = s->robot_run_of,
                                .workcell = s->workcell,
                                .assembly_hash = s->assembly_hash,
                                .server_version = s->server_version,
                                .mates_total = s->mates_total});
  ASSERT_TRUE(copy.ok()) << copy.status().ToString();
  ASSERT_EQ(*copy, id) << "both databases are fresh: the same id";
  ASSERT_TRUE(from.ReadFrames(id, 0, -1,
                              [&](const storage::FrameRecord& f) {
                                while (!to.EnqueueFrame(f)) std::this_thread::yield();
                                return true;
                              })
                  .ok());
  ASSERT_TRUE(from.ReadInputs(id, 0, -1,
                              [&](const storage::InputRecord& r) {
                                while (!to.EnqueueInput(r)) std::this_thread::yield();
                                return true;
                              })
                  .ok());
  ASSERT_TRUE(from.ReadEvents(id, {},
                              [&](const storage::EventRecord& e) {
                                while (!to.EnqueueEvent(e)) std::this_thread::yield();
                                return true;
                              })
                  .ok());
  ASSERT_TRUE(to.FinishSession(id, s->status, s->ended_us, s->stats).ok());
  ASSERT_TRUE(to.Flush().ok());
}

TEST_F(PgCapture, CaptureListShowAndCsvEqualSqlitesByteForByte) {
  auto rec = leap::LoadLeapJson(LeapFile("wave.json"));
  ASSERT_TRUE(rec.ok());
  auto s = NewSession();
  ASSERT_TRUE(Stream(s.id(), *rec, 2.0).ok());
  const auto ended = EndSession(s.id());
  ASSERT_GT(ended.frame_count(), 10);
  const std::string pg_list = List(), pg_csv = Csv(s.id());
  const democap::v1::Session pg_show = Show(s.id());
  EXPECT_EQ(pg_show.frame_count(), ended.frame_count());
  EXPECT_EQ(static_cast<int64_t>(std::count(pg_csv.begin(), pg_csv.end(), '\n')),
            ended.frame_count() + 1);
  server_.reset();

  const std::string file = (dir_ / "copy.db").string();
  {
    auto pg = storage::Database::Open(url_);
    ASSERT_TRUE(pg.ok()) << pg.status().ToString();
    auto lite = storage::Database::Open(file);
    ASSERT_TRUE(lite.ok()) << lite.status().ToString();
    CopySession(**pg, **lite, std::stoll(s.id()));
  }
  use_sqlite_ = true;
  StartServer();
  EXPECT_EQ(Csv(s.id()), pg_csv);
  const democap::v1::Session lite_show = Show(s.id());
  EXPECT_EQ(lite_show.SerializeAsString(), pg_show.SerializeAsString())
      << lite_show.DebugString() << "\nvs PostgreSQL\n"
      << pg_show.DebugString();
  EXPECT_EQ(List(), pg_list);
}

}  // namespace
}  // namespace democap::e2e
