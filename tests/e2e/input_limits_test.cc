// Limits on client input through a real server (issue 15, "Each defect in
// Why has a regression test"): a huge id answers at once with a short
// message and leaves the connection usable; invalid UTF-8 in any text
// field is INVALID_ARGUMENT naming it; out-of-range timestamps and
// non-canonical ids are refused; a stream's sequence and capture time must
// not go back (those samples are RESULT_REJECTED and the stream goes on).
#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "e2e_util.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;

const std::string kBadUtf8 = "ok\xff\xfe";

class InputLimits : public ServerFixture {
 protected:
  static void Deadline(grpc::ClientContext* ctx) {
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  }
  grpc::Status Get(const std::string& id) {
    v1::GetSessionRequest req;
    req.set_id(id);
    v1::Session out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    return sessions_->GetSession(&ctx, req, &out);
  }
  grpc::Status List(const v1::ListSessionsRequest& req) {
    v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    return sessions_->ListSessions(&ctx, req, &out);
  }
  grpc::Status Create(const v1::CreateSessionRequest& req) {
    v1::Session out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    return sessions_->CreateSession(&ctx, req, &out);
  }
  // One stream of `frames`; acks into `acks`.
  grpc::Status Send(const std::vector<v1::HandFrame>& frames, std::vector<v1::HandAck>* acks,
                    const std::string& metadata_session = "") {
    grpc::ClientContext ctx;
    Deadline(&ctx);
    if (!metadata_session.empty()) ctx.AddMetadata("democap-session", metadata_session);
    auto stream = tracker_->StreamHands(&ctx);
    for (const auto& f : frames)
      if (!stream->Write(f)) break;
    stream->WritesDone();
    v1::HandAck ack;
    while (stream->Read(&ack)) acks->push_back(ack);
    return stream->Finish();
  }
  static void ExpectInvalid(const grpc::Status& st, const std::string& field) {
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << field << ": " << st.error_message();
    EXPECT_EQ(st.error_message().rfind(field + ":", 0), 0u) << st.error_message();
    EXPECT_LT(st.error_message().size(), 300u);
  }
};

TEST_F(InputLimits, AMegabyteIdAnswersAtOnceShortlyAndTheConnectionGoesOn) {
  // 1 MB (10^6 bytes): under the server's 1 MiB message limit, so it reaches the handler.
  const std::string huge(1'000'000, '7');
  for (int call = 0; call < 3; ++call) {
    const auto t0 = std::chrono::steady_clock::now();
    grpc::Status st;
    if (call == 0) {
      st = Get(huge);
    } else if (call == 1) {
      v1::EndSessionRequest req;
      req.set_id(huge);
      v1::Session out;
      grpc::ClientContext ctx;
      Deadline(&ctx);
      st = sessions_->EndSession(&ctx, req, &out);
    } else {
      v1::HandFrame f;
      f.set_session_id(huge);
      std::vector<v1::HandAck> acks;
      st = Send({f}, &acks);
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ExpectInvalid(st, call == 2 ? "session_id" : "id");
    EXPECT_NE(st.error_message().find("(1000000 bytes)"), std::string::npos) << st.error_message();
    EXPECT_LT(s, 5.0) << "call " << call << " took " << s << " s";
    // The same connection's next call works.
    EXPECT_TRUE(List({}).ok());
  }
}

TEST_F(InputLimits, InvalidUtf8InEveryTextFieldNamesIt) {
  {
    v1::CreateSessionRequest r;
    r.set_name(kBadUtf8);
    ExpectInvalid(Create(r), "name");
  }
  {
    v1::CreateSessionRequest r;
    r.set_operator_(kBadUtf8);
    ExpectInvalid(Create(r), "operator");
  }
  {
    v1::CreateSessionRequest r;
    r.set_assembly(kBadUtf8);
    ExpectInvalid(Create(r), "assembly");
  }
  ExpectInvalid(Get(kBadUtf8), "id");
  {
    v1::ListSessionsRequest r;
    r.set_operator_(kBadUtf8);
    ExpectInvalid(List(r), "operator");
  }
  {
    v1::ListSessionsRequest r;
    r.set_assembly(kBadUtf8);
    ExpectInvalid(List(r), "assembly");
  }
  {
    v1::GetAssemblyRequest r;
    r.set_name(kBadUtf8);
    v1::Assembly out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    ExpectInvalid(sessions_->GetAssembly(&ctx, r, &out), "name");
  }
  {
    v1::HandFrame f;
    f.set_session_id(kBadUtf8);
    std::vector<v1::HandAck> acks;
    ExpectInvalid(Send({f}, &acks), "session_id");
  }
  {
    v1::SubscribeRequest r;
    r.set_session_id(kBadUtf8);
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto reader = viewer_->Subscribe(&ctx, r);
    v1::SceneUpdate u;
    while (reader->Read(&u)) {
    }
    ExpectInvalid(reader->Finish(), "session_id");
  }
  {
    v1::GetFramesRequest r;
    r.set_session_id(kBadUtf8);
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto reader = archive_->GetFrames(&ctx, r);
    v1::Frame f;
    while (reader->Read(&f)) {
    }
    ExpectInvalid(reader->Finish(), "session_id");
  }
  // Nothing was created by the refused calls.
  v1::ListSessionsResponse out;
  grpc::ClientContext ctx;
  ASSERT_TRUE(sessions_->ListSessions(&ctx, {}, &out).ok());
  EXPECT_EQ(out.sessions_size(), 0);
}

TEST_F(InputLimits, TimestampsOutOfRangeAreRefused) {
  struct Case {
    int64_t seconds;
    int32_t nanos;
    std::string field;
  };
  for (const Case& c :
       {Case{-1'000'000'000'000, 0, "created_after.seconds"},
        Case{1'000'000'000'000'000, 0, "created_after.seconds"}, Case{0, -1, "created_after.nanos"},
        Case{0, 2'000'000'000, "created_after.nanos"}}) {
    v1::ListSessionsRequest r;
    r.mutable_created_after()->set_seconds(c.seconds);
    r.mutable_created_after()->set_nanos(c.nanos);
    ExpectInvalid(List(r), c.field);
  }
  v1::ListSessionsRequest r;
  r.mutable_created_before()->set_nanos(-5);
  ExpectInvalid(List(r), "created_before.nanos");
  v1::ListSessionsRequest ok;
  ok.mutable_created_after()->set_seconds(253402300799);  // 9999-12-31T23:59:59Z
  EXPECT_TRUE(List(ok).ok());
}

TEST_F(InputLimits, OnlyCanonicalDecimalIdsNameASession) {
  const auto s = NewSession();
  ASSERT_EQ(s.id(), "1");
  EXPECT_TRUE(Get("1").ok());
  for (const char* id : {"01", "+1", " 1", "1 ", "1.0", "0"}) {
    ExpectInvalid(Get(id), "id");
  }
  EndSession(s.id());
}

TEST_F(InputLimits, SequenceAndCaptureTimeMustNotGoBack) {
  auto rec = leap::LoadLeapJson(LeapFile("pinch.json"));
  ASSERT_TRUE(rec.ok());
  const auto s = NewSession();
  auto sample = [&](uint64_t seq, int64_t t_us) {
    auto f = rec->frames[seq % rec->frames.size()].frame;
    f.set_session_id(s.id());
    f.set_sequence(seq);
    f.set_capture_time_us(t_us);
    return f;
  };
  std::vector<v1::HandAck> acks;
  auto st = Send({sample(10, 1000), sample(10, 2000),  // sequence repeats
                  sample(9, 3000),                     // goes back
                  sample(11, -1),                      // negative time
                  sample(12, 500),                     // time goes back
                  sample(13, 1000)},                   // equal time: accepted
                 &acks);
  EXPECT_TRUE(st.ok()) << st.error_message();
  std::map<std::pair<uint64_t, std::string>, int> rejected;
  for (const auto& a : acks) {
    if (a.result() != v1::HandAck::RESULT_REJECTED) continue;
    const std::string field = a.reason().substr(0, a.reason().find(':'));
    ++rejected[{a.sequence(), field}];
  }
  using Key = std::pair<uint64_t, std::string>;
  EXPECT_EQ(rejected.size(), 4u);
  EXPECT_EQ(rejected[Key(10, "sequence")], 1);
  EXPECT_EQ(rejected[Key(9, "sequence")], 1);
  EXPECT_EQ(rejected[Key(11, "capture_time_us")], 1);
  EXPECT_EQ(rejected[Key(12, "capture_time_us")], 1);
  EndSession(s.id());
  for (const auto& f : Frames(s.id()))
    for (const auto& h : f.hands()) {
      EXPECT_TRUE(h.input_sequence() == 10 || h.input_sequence() == 13)
          << "a refused sample was applied: " << h.input_sequence();
    }
}

}  // namespace
}  // namespace democap::e2e
