// The physical scene through the real server: a scripted hand streamed over
// gRPC grasps and carries the catalog's cube; events, stored frames and the
// CSV agree. On both backends (backend_fixture.h).
#include "tests/e2e/backend_fixture.h"
#include "tests/scene/scripted_hand.h"

namespace democap::e2e {
namespace {

class SceneThroughServer : public BackendFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
};

TEST_P(SceneThroughServer, ScriptedHandGraspsCarriesAndReleasesTheCube) {
  democap::v1::GetAssemblyRequest ga;
  ga.set_name("cube");
  democap::v1::Assembly assembly;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->GetAssembly(&ctx, ga, &assembly).ok());
  }
  ASSERT_EQ(assembly.instances_size(), 1);
  EXPECT_EQ(assembly.classes(0).indices_size(), 36);  // 12 triangles
  EXPECT_EQ(assembly.classes(0).color().r(), 200u);

  democap::v1::CreateSessionRequest req;
  req.set_assembly("cube");
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  const Eigen::Vector3d grip(0, 0.02, 0), palm = grip + Eigen::Vector3d(0, 0.08, 0.03);
  std::vector<democap::v1::HandFrame> script;
  auto send = [&](const Eigen::Vector3d& offset, double gap, int ticks) {
    for (int i = 0; i < ticks; ++i) {
      democap::v1::HandFrame f;
      f.set_session_id(s.id());
      f.set_sequence(script.size());
      *f.add_hands() =
          testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm + offset, grip + offset, gap);
      script.push_back(std::move(f));
    }
  };
  send({0, 0, 0}, 0.06, 10);
  send({0, 0, 0}, 0.039, 15);
  for (int i = 1; i <= 25; ++i) send(Eigen::Vector3d(0.1, 0.05, 0) * (i / 25.0), 0.039, 1);
  send({0.1, 0.05, 0}, 0.039, 10);
  send({0.1, 0.05, 0}, 0.08, 15);
  SessionWatcher watcher(channel_, s.id());
  ASSERT_TRUE(watcher.subscribed());
  ASSERT_TRUE(StreamPaced(s.id(), script).ok());
  // The cube falls back to the table: wait until it has not moved by 0.1 mm for 10 ticks.
  Eigen::Vector3d previous(0, 1, 0);
  int still = 0;
  ASSERT_TRUE(watcher.WaitFor([&](const democap::v1::Frame& f) {
    const auto& p = f.parts(0).pose().position_m();
    const Eigen::Vector3d x(p.x(), p.y(), p.z());
    still = (x - previous).norm() < 1e-4 ? still + 1 : 0;
    previous = x;
    return f.hands_size() == 0 && still >= 10;
  })) << "the cube did not come to rest";
  EndSession(s.id());

  auto frames = Frames(s.id());
  int64_t grasp_tick = -1, release_tick = -1;
  for (const auto& f : frames)
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_GRASP) grasp_tick = f.tick();
      if (e.kind() == democap::v1::EVENT_KIND_RELEASE) release_tick = f.tick();
    }
  ASSERT_GE(grasp_tick, 0);
  ASSERT_GT(release_tick, grasp_tick);
  // Stored events agree with the frames'.
  democap::v1::GetEventsRequest er;
  er.set_session_id(s.id());
  er.add_kinds(democap::v1::EVENT_KIND_GRASP);
  er.add_kinds(democap::v1::EVENT_KIND_RELEASE);
  democap::v1::GetEventsResponse events;
  {
    grpc::ClientContext c2;
    ASSERT_TRUE(archive_->GetEvents(&c2, er, &events).ok());
  }
  ASSERT_EQ(events.events_size(), 2);
  EXPECT_EQ(events.events(0).tick(), grasp_tick);
  EXPECT_EQ(events.events(0).part(), "cube");
  EXPECT_EQ(events.events(0).hand(), democap::v1::HAND_SIDE_RIGHT);
  EXPECT_EQ(events.events(1).tick(), release_tick);
  for (const auto& f : frames) {
    ASSERT_EQ(f.parts_size(), 1);
    const bool held = f.tick() >= grasp_tick && f.tick() < release_tick;
    EXPECT_EQ(f.parts(0).grasped_by(),
              held ? democap::v1::GRASP_HOLDER_RIGHT : democap::v1::GRASP_HOLDER_NONE)
        << "tick " << f.tick();
    EXPECT_EQ(f.parts(0).collider(),
              held ? democap::v1::COLLIDER_LEVEL_FAST : democap::v1::COLLIDER_LEVEL_ACCURATE);
    EXPECT_GT(f.parts(0).pose().position_m().y(), 0.015) << "never below the table";
  }
  // Carried 10 cm along x; back on the table after the release.
  const auto& last = frames.back().parts(0).pose().position_m();
  EXPECT_NEAR(last.x(), 0.1, 0.01);
  EXPECT_NEAR(last.y(), 0.02, 0.002);

  // The CSV carries the cube's pose and grasped value.
  grpc::ClientContext c3;
  democap::v1::ExportCsvRequest cr;
  cr.set_session_id(s.id());
  auto csv_reader = archive_->ExportCsv(&c3, cr);
  std::string csv;
  democap::v1::CsvChunk chunk;
  while (csv_reader->Read(&chunk)) csv += chunk.data();
  ASSERT_TRUE(csv_reader->Finish().ok());
  EXPECT_NE(csv.find(",cube_x,cube_y,cube_z,cube_qw,cube_qx,cube_qy,cube_qz,cube_grasped"),
            std::string::npos);
  // The grasped cell, then the mapping columns (issue 14: mode, tracked palm, distance).
  EXPECT_NE(csv.find(",right,"), std::string::npos);
  EXPECT_NE(csv.find(",none,"), std::string::npos);
  EXPECT_NE(csv.find(",right_contact_thumb"), std::string::npos);

  // Re-simulating the stored session gives the same frames, byte for byte.
  democap::v1::ResimulateRequest rr;
  rr.set_session_id(s.id());
  democap::v1::ResimulateResponse resim;
  grpc::ClientContext c4;
  auto st = archive_->Resimulate(&c4, rr, &resim);
  ASSERT_TRUE(st.ok()) << st.error_message();
  EXPECT_TRUE(resim.identical());
  EXPECT_EQ(resim.frames(), static_cast<int64_t>(frames.size()));
  auto again = Frames(resim.new_session_id());
  ASSERT_EQ(again.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i)
    ASSERT_EQ(again[i].SerializeAsString(), frames[i].SerializeAsString()) << "tick " << i;
  democap::v1::Session resimulated;
  democap::v1::GetSessionRequest g;
  g.set_id(resim.new_session_id());
  grpc::ClientContext c5;
  ASSERT_TRUE(sessions_->GetSession(&c5, g, &resimulated).ok());
  EXPECT_EQ(resimulated.resimulated_from(), s.id());
  EXPECT_EQ(resimulated.status(), democap::v1::SESSION_STATUS_ENDED);
}

DEMOCAP_ON_BOTH_BACKENDS(SceneThroughServer);

}  // namespace
}  // namespace democap::e2e
