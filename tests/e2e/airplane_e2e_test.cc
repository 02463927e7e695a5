// The whole airplane, bolt included (turned home by the scripted hand),
// assembled by scripted hands through the real server on loopback: the
// stored events, frames and CSV agree, and re-simulating the session gives
// identical frames. On both backends (backend_fixture.h).
#include "server/scene/assembly_loader.h"
#include "tests/e2e/backend_fixture.h"
#include "tests/scene/airplane_script.h"

namespace democap::e2e {
namespace {

class AirplaneThroughServer : public BackendFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
};

TEST_P(AirplaneThroughServer, AssembledSessionAgreesWithItsRecordAndResimulates) {
  auto model =
      scene::LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/airplane",
                                std::make_shared<geometry::PointColliderCache>());
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const auto script = testing::ScriptAssembly(**model, {"bu_bl", "wt_bu", "c_wt", "bolt"});

  democap::v1::CreateSessionRequest req;
  req.set_assembly("airplane");
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  {
    std::vector<democap::v1::HandFrame> samples(script.size());
    for (size_t i = 0; i < script.size(); ++i) {
      samples[i].set_sequence(i);
      *samples[i].add_hands() = script[i];
    }
    ASSERT_TRUE(StreamPaced(s.id(), samples).ok());
  }
  auto ended = EndSession(s.id());
  auto frames = Frames(s.id());
  ASSERT_EQ(static_cast<int64_t>(frames.size()), ended.frame_count());

  // Events in the frames, in order, equal the stored events.
  std::vector<std::string> assembled;
  std::vector<std::pair<int64_t, int>> from_frames;
  for (const auto& f : frames)
    for (const auto& e : f.events()) {
      from_frames.emplace_back(e.tick(), e.kind());
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
    }
  EXPECT_EQ(assembled, (std::vector<std::string>{"bu_bl", "wt_bu", "c_wt", "bolt"}));
  democap::v1::GetEventsRequest er;
  er.set_session_id(s.id());
  democap::v1::GetEventsResponse events;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->GetEvents(&ctx, er, &events).ok());
  }
  std::vector<std::pair<int64_t, int>> stored;
  for (const auto& e : events.events()) stored.emplace_back(e.tick(), e.kind());
  EXPECT_EQ(stored, from_frames);

  // The CSV has a row per frame; its grasped column follows the frames'.
  grpc::ClientContext cctx;
  democap::v1::ExportCsvRequest cr;
  cr.set_session_id(s.id());
  auto csv_reader = archive_->ExportCsv(&cctx, cr);
  std::string csv;
  democap::v1::CsvChunk chunk;
  while (csv_reader->Read(&chunk)) csv += chunk.data();
  ASSERT_TRUE(csv_reader->Finish().ok());
  std::vector<std::string> lines;
  for (size_t pos = 0, nl; (nl = csv.find('\n', pos)) != std::string::npos; pos = nl + 1)
    lines.push_back(csv.substr(pos, nl - pos));
  ASSERT_EQ(lines.size(), frames.size() + 1);
  auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    size_t pos = 0;
    for (size_t c; (c = line.find(',', pos)) != std::string::npos; pos = c + 1)
      out.push_back(line.substr(pos, c - pos));
    out.push_back(line.substr(pos));
    return out;
  };
  const auto header = cells(lines[0]);
  const auto col = std::find(header.begin(), header.end(), "wing_top_grasped") - header.begin();
  ASSERT_LT(static_cast<size_t>(col), header.size());
  int grasped_rows = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto row = cells(lines[i + 1]);
    std::string expect = "none";
    for (const auto& p : frames[i].parts())
      if (p.instance() == "wing_top" && p.grasped_by() == democap::v1::GRASP_HOLDER_RIGHT)
        expect = "right";
    ASSERT_EQ(row[col], expect) << "tick " << i;
    grasped_rows += expect == "right";
  }
  EXPECT_GT(grasped_rows, 30);

  democap::v1::ResimulateRequest rr;
  rr.set_session_id(s.id());
  democap::v1::ResimulateResponse resim;
  grpc::ClientContext rctx;
  ASSERT_TRUE(archive_->Resimulate(&rctx, rr, &resim).ok());
  EXPECT_TRUE(resim.identical());
  EXPECT_EQ(resim.frames(), static_cast<int64_t>(frames.size()));

  // Re-simulated with a stricter radius (0.5 mm: the script lets go of each
  // part 4 mm above its mate pose), the same inputs assemble nothing: the
  // new session differs, and none of its frames carries an ASSEMBLED event.
  {
    democap::v1::ResimulateRequest strict;
    strict.set_session_id(s.id());
    strict.set_radius_m(0.0005);
    democap::v1::ResimulateResponse out;
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->Resimulate(&ctx, strict, &out).ok());
    EXPECT_FALSE(out.identical());
    EXPECT_NE(out.new_session_id(), resim.new_session_id());
    int assembled_strict = 0;
    for (const auto& f : Frames(out.new_session_id()))
      for (const auto& e : f.events())
        assembled_strict += e.kind() == democap::v1::EVENT_KIND_ASSEMBLED;
    EXPECT_EQ(assembled_strict, 0);
  }

  // The plan's sequence is the session's ASSEMBLED events in order.
  democap::v1::ExtractPlanRequest pr;
  pr.set_session_id(s.id());
  democap::v1::AssemblyPlan plan;
  grpc::ClientContext pctx;
  auto pst = archive_->ExtractPlan(&pctx, pr, &plan);
  ASSERT_TRUE(pst.ok()) << pst.error_message();
  std::vector<std::string> planned;
  for (const auto& step : plan.steps()) planned.push_back(step.mate());
  EXPECT_EQ(planned, assembled);
  for (const auto& step : plan.steps())
    EXPECT_EQ(step.hand(), democap::v1::HAND_SIDE_RIGHT) << step.mate();
}

DEMOCAP_ON_BOTH_BACKENDS(AirplaneThroughServer);

}  // namespace
}  // namespace democap::e2e
