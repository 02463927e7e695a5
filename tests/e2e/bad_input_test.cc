// Bad input of every kind gets a precise status and changes nothing else.
#include <cmath>
#include <limits>

#include "e2e_util.h"

namespace democap::e2e {
namespace {

class BadInput : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    auto rec = leap::LoadLeapJson(LeapFile("pinch.json"));
    ASSERT_TRUE(rec.ok());
    rec_ = std::move(rec).value();
  }
  // Sends `frames` on one stream and returns its status; its acks in `acks`.
  grpc::Status Send(const std::vector<democap::v1::HandFrame>& frames,
                    std::vector<democap::v1::HandAck>* acks = nullptr) {
    grpc::ClientContext ctx;
    auto stream = tracker_->StreamHands(&ctx);
    for (const auto& f : frames)
      if (!stream->Write(f)) break;
    stream->WritesDone();
    democap::v1::HandAck ack;
    while (stream->Read(&ack))
      if (acks) acks->push_back(ack);
    return stream->Finish();
  }
  // The ack of `sequence` among `acks`, or a default one.
  static democap::v1::HandAck AckOf(const std::vector<democap::v1::HandAck>& acks,
                                    uint64_t sequence) {
    for (const auto& a : acks)
      if (a.sequence() == sequence) return a;
    ADD_FAILURE() << "no ack for sequence " << sequence;
    return {};
  }
  democap::v1::HandFrame Sample(const std::string& session, int i) {
    auto f = rec_.frames[i].frame;
    f.set_session_id(session);
    return f;
  }
  leap::LeapRecording rec_;
};

// An invalid sample is RESULT_REJECTED with a reason naming the field and
// its sequence, and the stream goes on (hand.proto's HandAck).
TEST_F(BadInput, NaNIsRejectedNamingTheFieldAndTheStreamGoesOn) {
  auto s = NewSession();
  auto bad = Sample(s.id(), 1);
  bad.mutable_hands(0)->mutable_palm_position_m()->set_x(std::numeric_limits<double>::quiet_NaN());
  std::vector<democap::v1::HandAck> acks;
  auto st = Send({Sample(s.id(), 0), bad}, &acks);
  EXPECT_TRUE(st.ok()) << st.error_message();
  const auto ack = AckOf(acks, 1);
  EXPECT_EQ(ack.result(), democap::v1::HandAck::RESULT_REJECTED);
  EXPECT_NE(ack.reason().find("hands[0].palm_position_m.x"), std::string::npos) << ack.reason();
  EXPECT_NE(ack.reason().find("sequence 1"), std::string::npos) << ack.reason();
  auto ended = EndSession(s.id());
  // Nothing of the bad sample was applied: every stored hand comes from sample 0.
  for (const auto& f : Frames(s.id()))
    for (const auto& h : f.hands()) {
      EXPECT_EQ(h.input_sequence(), 0u);
      EXPECT_TRUE(std::isfinite(h.hand().palm_position_m().x()));
    }
}

TEST_F(BadInput, NonUnitQuaternionIsRejectedNamingTheField) {
  auto s = NewSession();
  auto bad = Sample(s.id(), 0);
  bad.mutable_hands(0)->mutable_digits(1)->mutable_bones(2)->mutable_rotation()->set_w(0.2);
  std::vector<democap::v1::HandAck> acks;
  auto st = Send({bad}, &acks);
  EXPECT_TRUE(st.ok()) << st.error_message();
  const auto ack = AckOf(acks, 0);
  EXPECT_EQ(ack.result(), democap::v1::HandAck::RESULT_REJECTED);
  EXPECT_NE(ack.reason().find("hands[0].digits[1].bones[2].rotation"), std::string::npos)
      << ack.reason();
  EXPECT_NE(ack.reason().find("unit quaternion"), std::string::npos);
  EndSession(s.id());
  for (const auto& f : Frames(s.id())) EXPECT_EQ(f.hands_size(), 0);
}

TEST_F(BadInput, UnknownSessionIsNotFound) {
  auto st = Send({Sample("987654", 0)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(st.error_message().find("987654"), std::string::npos);
  auto st2 = Send({Sample("not-a-number", 0)});
  EXPECT_EQ(st2.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st2.error_message().find("session_id"), std::string::npos);
  auto st3 = Send({Sample("", 0)});
  EXPECT_EQ(st3.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(BadInput, EndedSessionRefusesSamples) {
  auto s = NewSession();
  EndSession(s.id());
  auto st = Send({Sample(s.id(), 0)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(st.error_message().find("not live"), std::string::npos) << st.error_message();
}

// Chosen rule: the first stream to send a hand side owns it until it closes;
// a second stream sending that side is ended with ALREADY_EXISTS and the
// first stream goes on undisturbed.
TEST_F(BadInput, SecondTrackerClaimingTheSameHandIsAlreadyExists) {
  auto s = NewSession();
  grpc::ClientContext ctx1;
  auto first = tracker_->StreamHands(&ctx1);
  democap::v1::HandAck ack;
  // The ack of sample 0 comes after its tick: the first stream owns the right hand by then.
  ASSERT_TRUE(first->Write(Sample(s.id(), 0)));
  ASSERT_TRUE(first->Read(&ack));
  EXPECT_EQ(ack.sequence(), 0u);
  int applied = ack.result() == democap::v1::HandAck::RESULT_APPLIED;
  auto st = Send({Sample(s.id(), 1)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_NE(st.error_message().find("right hand"), std::string::npos) << st.error_message();
  // The first stream goes on undisturbed: each sample, sent after the previous one's ack, is
  // the newest of its tick and applied.
  for (int i = 2; i < 10; ++i) {
    ASSERT_TRUE(first->Write(Sample(s.id(), i)));
    ASSERT_TRUE(first->Read(&ack));
    EXPECT_EQ(ack.sequence(), static_cast<uint64_t>(i));
    applied += ack.result() == democap::v1::HandAck::RESULT_APPLIED;
  }
  first->WritesDone();
  while (first->Read(&ack)) ADD_FAILURE() << "an ack for no sample: " << ack.sequence();
  EXPECT_TRUE(first->Finish().ok());
  EXPECT_EQ(applied, 9);
  EndSession(s.id());
  for (const auto& f : Frames(s.id()))
    for (const auto& h : f.hands())
      EXPECT_NE(h.input_sequence(), 1u) << "the refused sample was applied";
}

TEST_F(BadInput, BadRequestsNameTheirField) {
  democap::v1::GetFramesRequest req;
  req.set_session_id("abc");
  grpc::ClientContext ctx;
  auto reader = archive_->GetFrames(&ctx, req);
  democap::v1::Frame f;
  while (reader->Read(&f)) {
  }
  auto st = reader->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("session_id"), std::string::npos);

  democap::v1::CreateSessionRequest cr;
  cr.set_assembly("no-such-assembly");
  democap::v1::Session out;
  grpc::ClientContext ctx2;
  auto st2 = sessions_->CreateSession(&ctx2, cr, &out);
  EXPECT_EQ(st2.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(st2.error_message().find("no-such-assembly"), std::string::npos);

  democap::v1::ListSessionsRequest lr;
  lr.set_page_size(5000);
  democap::v1::ListSessionsResponse lo;
  grpc::ClientContext ctx3;
  auto st3 = sessions_->ListSessions(&ctx3, lr, &lo);
  EXPECT_EQ(st3.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st3.error_message().find("page_size"), std::string::npos);

  democap::v1::SubscribeRequest sr;
  sr.set_session_id("1");
  sr.set_decimation(-3);
  grpc::ClientContext ctx4;
  auto sub = viewer_->Subscribe(&ctx4, sr);
  democap::v1::SceneUpdate u;
  while (sub->Read(&u)) {
  }
  auto st4 = sub->Finish();
  EXPECT_EQ(st4.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st4.error_message().find("decimation"), std::string::npos);
}

}  // namespace
}  // namespace democap::e2e
