// The hand mapping through a real server (issue 14): options validated at
// CreateSession and SetHandMapping (INVALID_ARGUMENT naming the field), a
// cube session whose empty hand goes from position to velocity control by
// the switching rule and back by an override set live, the frames carrying
// tracked and virtual hands with no jump at a switch, GetSession and the CSV
// showing the mapping, and Resimulate reproducing it bit for bit.
#include "e2e_util.h"
#include "server/core/hand_mapping.h"
#include "tests/scene/scripted_hand.h"

namespace democap::e2e {
namespace {

using democap::v1::HandControlMode;

class HandMappingE2e : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
  grpc::Status Create(const democap::v1::CreateSessionRequest& req, democap::v1::Session* s) {
    grpc::ClientContext ctx;
    return sessions_->CreateSession(&ctx, req, s);
  }
  grpc::Status Set(const std::string& id, const democap::v1::HandMapping& m) {
    democap::v1::SetHandMappingRequest req;
    req.set_session_id(id);
    *req.mutable_mapping() = m;
    democap::v1::SetHandMappingResponse resp;
    grpc::ClientContext ctx;
    return sessions_->SetHandMapping(&ctx, req, &resp);
  }
  // A right hand, open, its palm at `palm` (tracker = world).
  static democap::v1::HandFrame Sample(uint64_t seq, const Eigen::Vector3d& palm) {
    democap::v1::HandFrame f;
    f.set_sequence(seq);
    *f.add_hands() = testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm,
                                            palm + Eigen::Vector3d(0, -0.05, -0.03), 0.08);
    return f;
  }
};

void ExpectInvalid(const grpc::Status& st, const std::string& prefix) {
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_EQ(st.error_message().rfind(prefix, 0), 0u) << st.error_message();
}

TEST_F(HandMappingE2e, BadOptionsAreInvalidArgumentNamingTheField) {
  democap::v1::CreateSessionRequest req;
  req.set_assembly("cube");
  democap::v1::Session s;
  req.mutable_hand_mapping()->set_velocity_gain_per_s(-2);
  ExpectInvalid(Create(req, &s), "hand_mapping.velocity_gain_per_s: -2 is negative");
  req.mutable_hand_mapping()->Clear();
  req.mutable_hand_mapping()->set_dead_zone_m(std::nan(""));
  ExpectInvalid(Create(req, &s), "hand_mapping.dead_zone_m: NaN");
  req.mutable_hand_mapping()->Clear();
  req.mutable_hand_mapping()->set_dead_zone_m(0.3);
  ExpectInvalid(Create(req, &s), "hand_mapping.dead_zone_m: 0.3 m is not below cap_m 0.15 m");

  req.clear_hand_mapping();
  ASSERT_TRUE(Create(req, &s).ok());
  EXPECT_FALSE(s.has_hand_mapping());
  democap::v1::HandMapping m;
  m.set_cap_m(-0.1);
  ExpectInvalid(Set(s.id(), m), "mapping.cap_m: -0.1 is negative");
  m.Clear();
  m.set_fine_distance_m(0.2);
  ExpectInvalid(Set(s.id(), m), "mapping.fine_distance_m: 0.2 m is not below gross_distance_m");
  {
    democap::v1::SetHandMappingRequest req2;
    req2.set_session_id(s.id());
    democap::v1::SetHandMappingResponse resp;
    grpc::ClientContext ctx;
    ExpectInvalid(sessions_->SetHandMapping(&ctx, req2, &resp), "mapping: missing");
  }
  ExpectInvalid(Set("01", democap::v1::HandMapping()), "session_id");
  EXPECT_TRUE(Set(s.id(), democap::v1::HandMapping()).ok());
  EndSession(s.id());
  EXPECT_EQ(Set(s.id(), democap::v1::HandMapping()).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(Set("999999", democap::v1::HandMapping()).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(HandMappingE2e, RuleAndOverrideSwitchWithoutJumpAndResimulateIdentically) {
  democap::v1::CreateSessionRequest req;
  req.set_assembly("cube");
  req.mutable_hand_mapping();  // every default
  democap::v1::Session s;
  ASSERT_TRUE(Create(req, &s).ok());
  ASSERT_TRUE(s.has_hand_mapping());
  EXPECT_EQ(s.hand_mapping().gross_distance_m(), core::kDefaultGrossDistanceM);

  // Above the cube (position mode), then away along +x: beyond 0.15 m from
  // the cube the rule switches to velocity; held 0.1 m further, the virtual
  // hand moves on (the tracked hand stops 0.2 m out, about 0.085 m past
  // the neutral point: 3·(0.085 − 0.02) ≈ 0.2 m/s).
  std::vector<democap::v1::HandFrame> part1;
  uint64_t seq = 0;
  const Eigen::Vector3d above(0, 0.12, 0);
  for (int i = 0; i < 20; ++i) part1.push_back(Sample(seq++, above));
  for (int i = 1; i <= 40; ++i)
    part1.push_back(Sample(seq++, above + Eigen::Vector3d(0.005 * i, 0, 0)));
  for (int i = 0; i < 50; ++i) part1.push_back(Sample(seq++, above + Eigen::Vector3d(0.2, 0, 0)));
  ASSERT_TRUE(StreamPaced(s.id(), part1).ok());
  // Live: an override to position mode; the hand comes back where it left.
  democap::v1::HandMapping m;
  m.set_right_mode(democap::v1::HAND_CONTROL_MODE_POSITION);
  ASSERT_TRUE(Set(s.id(), m).ok());
  std::vector<democap::v1::HandFrame> part2;
  for (int i = 0; i < 20; ++i)
    part2.push_back(Sample(seq++, above + Eigen::Vector3d(0.2, 0, 0.001 * i)));
  ASSERT_TRUE(StreamPaced(s.id(), part2).ok());
  {
    democap::v1::GetSessionRequest g;
    g.set_id(s.id());
    democap::v1::Session live;
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->GetSession(&ctx, g, &live).ok());
    EXPECT_EQ(live.hand_mapping().right_mode(), democap::v1::HAND_CONTROL_MODE_POSITION);
  }
  EndSession(s.id());

  const auto frames = Frames(s.id());
  std::vector<HandControlMode> modes;
  bool has_prev = false;
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  double max_virtual_x = 0;
  for (const auto& f : frames) {
    if (f.hands_size() == 0) {
      has_prev = false;
      continue;
    }
    ASSERT_TRUE(f.has_hand_mapping()) << "tick " << f.tick();
    const auto& hs = f.hands(0);
    ASSERT_TRUE(hs.has_tracked());
    const Eigen::Vector3d v = core::ToEigen(hs.hand().palm_position_m());
    max_virtual_x = std::max(max_virtual_x, v.x());
    // The hand's orientation is the tracked one's.
    EXPECT_EQ(hs.hand().palm_orientation().SerializeAsString(),
              hs.tracked().palm_orientation().SerializeAsString());
    if (modes.empty() || modes.back() != hs.mode()) {
      if (has_prev && !modes.empty()) {
        const double allowed = core::ToEigen(hs.hand().palm_velocity_m_s()).norm() * 0.02;
        EXPECT_LT((v - prev).norm(), allowed + 0.001) << "switch at tick " << f.tick();
      }
      modes.push_back(hs.mode());
    }
    prev = v;
    has_prev = true;
  }
  EXPECT_EQ(modes, (std::vector<HandControlMode>{democap::v1::HAND_CONTROL_MODE_POSITION,
                                                 democap::v1::HAND_CONTROL_MODE_VELOCITY,
                                                 democap::v1::HAND_CONTROL_MODE_POSITION}));
  // Beyond the tracked hand's 0.2 m: velocity mode carried it further.
  EXPECT_GT(max_virtual_x, 0.28);

  democap::v1::ResimulateRequest rr;
  rr.set_session_id(s.id());
  democap::v1::ResimulateResponse same;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->Resimulate(&ctx, rr, &same).ok());
  }
  EXPECT_TRUE(same.identical()) << same.first_difference_tick() << ": " << same.first_difference();
  const auto again = Frames(same.new_session_id());
  ASSERT_EQ(again.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i)
    ASSERT_EQ(again[i].SerializeAsString(), frames[i].SerializeAsString()) << "tick " << i;

  democap::v1::ExportCsvRequest er;
  er.set_session_id(s.id());
  grpc::ClientContext ctx;
  auto reader = archive_->ExportCsv(&ctx, er);
  std::string csv;
  democap::v1::CsvChunk chunk;
  while (reader->Read(&chunk)) csv += chunk.data();
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_NE(csv.find(",right_mode,right_tracked_palm_x,"), std::string::npos);
  EXPECT_NE(csv.find(",velocity,"), std::string::npos);
}

}  // namespace
}  // namespace democap::e2e
