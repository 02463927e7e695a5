// Re-simulation reports where it diverges: the airplane captured through the
// server, re-simulated unchanged, is identical frame for frame, state hashes
// included; re-simulated with a far stricter θ1 it names the first tick whose
// frame differs and that frame's first differing field.
#include "e2e_util.h"
#include "server/scene/assembly_loader.h"
#include "tests/scene/airplane_script.h"

namespace democap::e2e {
namespace {

class ResimDifference : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }

  democap::v1::ResimulateResponse Resim(const std::string& id, double theta1_deg) {
    democap::v1::ResimulateRequest rr;
    rr.set_session_id(id);
    rr.set_theta1_deg(theta1_deg);
    democap::v1::ResimulateResponse out;
    grpc::ClientContext ctx;
    auto st = archive_->Resimulate(&ctx, rr, &out);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return out;
  }
};

TEST_F(ResimDifference, UnchangedIsIdenticalWithHashesAndStricterTheta1NamesTheFirstDifference) {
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
    grpc::ClientContext ctx;
    ctx.AddMetadata("democap-session", s.id());
    auto stream = tracker_->StreamHands(&ctx);
    std::thread reader([&] {
      democap::v1::HandAck ack;
      while (stream->Read(&ack)) {
      }
    });
    // Samples at the tracker's 50 Hz, one per tick.
    const auto start = std::chrono::steady_clock::now();
    for (size_t i = 0; i < script.size(); ++i) {
      democap::v1::HandFrame f;
      f.set_sequence(i);
      *f.add_hands() = script[i];
      ASSERT_TRUE(stream->Write(f));
      std::this_thread::sleep_until(start + std::chrono::milliseconds(20 * (i + 1)));
    }
    stream->WritesDone();
    reader.join();  // every sample acknowledged
    ASSERT_TRUE(stream->Finish().ok());
  }
  auto ended = EndSession(s.id());
  const auto frames = Frames(s.id());
  ASSERT_EQ(static_cast<int64_t>(frames.size()), ended.frame_count());
  ASSERT_GT(frames.size(), script.size() / 2);

  const auto same = Resim(s.id(), 0);
  EXPECT_TRUE(same.identical());
  EXPECT_EQ(same.first_difference_tick(), -1);
  EXPECT_EQ(same.first_difference(), "");
  const auto again = Frames(same.new_session_id());
  ASSERT_EQ(again.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    ASSERT_NE(frames[i].state_hash(), 0u) << "tick " << frames[i].tick();
    ASSERT_EQ(again[i].state_hash(), frames[i].state_hash()) << "tick " << frames[i].tick();
  }

  // θ1 = 0.0001°: no mate's Y axes agree that well, so the first mate is
  // not made where the original made it.
  const auto strict = Resim(s.id(), 0.0001);
  EXPECT_FALSE(strict.identical());
  const auto changed = Frames(strict.new_session_id());
  ASSERT_EQ(changed.size(), frames.size());
  size_t first = 0;
  while (first < frames.size() &&
         changed[first].SerializeAsString() == frames[first].SerializeAsString())
    ++first;
  ASSERT_LT(first, frames.size());
  EXPECT_EQ(strict.first_difference_tick(), frames[first].tick());
  EXPECT_NE(changed[first].state_hash(), frames[first].state_hash());
  // A field path and both values, e.g. "modified: parts[2].pose.position_m.x: 0.1 -> 0.2".
  EXPECT_EQ(strict.first_difference().rfind("modified: parts[", 0), 0u)
      << strict.first_difference();
  EXPECT_NE(strict.first_difference().find(" -> "), std::string::npos) << strict.first_difference();
}

}  // namespace
}  // namespace democap::e2e
