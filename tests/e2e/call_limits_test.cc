// Caps on calls that hold server resources (issue 15 item 4), through a real
// server with each cap set to 2: a third viewer of one session, a third hand
// stream from one peer, a third archive read at once are RESOURCE_EXHAUSTED
// naming the cap, its value and its flag; the calls already running go on,
// and the slot comes back when one of them ends.
#include <chrono>
#include <thread>

#include "e2e_util.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;
using Clock = std::chrono::steady_clock;

class CallLimitsE2e : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->limits.max_viewers_per_session = 2;
    c->limits.max_streams_per_peer = 2;
    c->limits.max_archive_reads = 2;
  }
  static void ExpectExhausted(const grpc::Status& st, const std::string& what,
                              const std::string& flag) {
    EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
    EXPECT_NE(st.error_message().find(what), std::string::npos) << st.error_message();
    EXPECT_NE(st.error_message().find("the limit is 2"), std::string::npos) << st.error_message();
    EXPECT_NE(st.error_message().find(flag), std::string::npos) << st.error_message();
  }
};

// One Subscribe; open() once its first update arrived (the server holds its slot).
struct Viewer {
  Viewer(v1::ViewerService::Stub* stub, const std::string& session) {
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    v1::SubscribeRequest req;
    req.set_session_id(session);
    reader = stub->Subscribe(&ctx, req);
    v1::SceneUpdate u;
    open = reader->Read(&u);
  }
  grpc::Status Close() {
    ctx.TryCancel();
    v1::SceneUpdate u;
    while (reader->Read(&u)) {
    }
    return reader->Finish();
  }
  grpc::ClientContext ctx;
  std::unique_ptr<grpc::ClientReader<v1::SceneUpdate>> reader;
  bool open = false;
};

TEST_F(CallLimitsE2e, AThirdViewerOfOneSessionIsRefusedAnotherSessionsIsNot) {
  const std::string a = NewSession().id(), b = NewSession().id();
  auto v1a = std::make_unique<Viewer>(viewer_.get(), a);
  Viewer v2a(viewer_.get(), a);
  ASSERT_TRUE(v1a->open && v2a.open);
  Viewer v3a(viewer_.get(), a);
  EXPECT_FALSE(v3a.open);
  ExpectExhausted(v3a.reader->Finish(), "viewers of session " + a, "--max-viewers-per-session");
  Viewer vb(viewer_.get(), b);  // the cap is per session
  EXPECT_TRUE(vb.open);
  // The first viewer leaves: its slot comes back (the server notices the
  // cancel on its next 200 ms poll), the second never stopped.
  v1a->Close();
  v1a.reset();
  bool reopened = false;
  for (const auto end = Clock::now() + std::chrono::seconds(10); !reopened && Clock::now() < end;) {
    Viewer again(viewer_.get(), a);
    reopened = again.open;
    if (reopened) again.Close();
  }
  EXPECT_TRUE(reopened);
  v1::SceneUpdate u;
  EXPECT_TRUE(v2a.reader->Read(&u));
  v2a.Close();
  vb.Close();
}

TEST_F(CallLimitsE2e, AThirdHandStreamFromOnePeerIsRefused) {
  const std::string a = NewSession().id(), b = NewSession().id();
  struct Stream {
    grpc::ClientContext ctx;
    std::unique_ptr<grpc::ClientReaderWriter<v1::HandFrame, v1::HandAck>> rw;
    bool acked = false;
  };
  // A sample with nothing but the session: RESULT_REJECTED, and the stream
  // goes on (tracker.proto), so its ack shows the stream holds its slot.
  const auto open = [&](Stream* s, const std::string& session) {
    s->ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    s->rw = tracker_->StreamHands(&s->ctx);
    v1::HandFrame f;
    f.set_session_id(session);
    f.set_sequence(1);
    v1::HandAck ack;
    s->acked = s->rw->Write(f) && s->rw->Read(&ack);
  };
  Stream s1, s2, s3;
  open(&s1, a);
  open(&s2, b);  // per peer, whatever the session
  ASSERT_TRUE(s1.acked && s2.acked);
  open(&s3, a);
  EXPECT_FALSE(s3.acked);
  ExpectExhausted(s3.rw->Finish(), "hand streams of ipv4:127.0.0.1", "--max-streams-per-peer");
  s1.rw->WritesDone();
  v1::HandAck ack;
  while (s1.rw->Read(&ack)) {
  }
  EXPECT_TRUE(s1.rw->Finish().ok());
  Stream s4;  // s1's slot is back once its handler returned
  open(&s4, a);
  EXPECT_TRUE(s4.acked);
  for (Stream* s : {&s2, &s4}) {
    s->rw->WritesDone();
    while (s->rw->Read(&ack)) {
    }
    s->rw->Finish();
  }
}

TEST_F(CallLimitsE2e, AThirdArchiveReadAtOnceIsRefused) {
  const std::string id = NewSession().id();
  SessionWatcher(channel_, id).WaitForTick(150);
  EndSession(id);
  // A client window of 1 KiB without BDP growth: a reader that reads one
  // frame and stops keeps the server's GetFrames blocked in Write, its slot held.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 1024);
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  const auto open = [&](grpc::ClientContext* ctx, v1::Frame* first) {
    auto ch =
        grpc::CreateCustomChannel(server_->address(), grpc::InsecureChannelCredentials(), args);
    auto stub = v1::ArchiveService::NewStub(ch);
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    v1::GetFramesRequest req;
    req.set_session_id(id);
    auto r = stub->GetFrames(ctx, req);
    const bool ok = r->Read(first);
    return std::make_tuple(std::move(ch), std::move(stub), std::move(r), ok);
  };
  grpc::ClientContext c1, c2, c3;
  v1::Frame f;
  auto [ch1, st1, r1, ok1] = open(&c1, &f);
  auto [ch2, st2, r2, ok2] = open(&c2, &f);
  ASSERT_TRUE(ok1 && ok2);
  auto [ch3, st3, r3, ok3] = open(&c3, &f);
  EXPECT_FALSE(ok3);
  ExpectExhausted(r3->Finish(), "archive reads at once", "--max-archive-reads");
  // Each running read still delivers every frame of the session.
  int64_t n = 1;
  while (r1->Read(&f)) ++n;
  EXPECT_TRUE(r1->Finish().ok());
  EXPECT_GE(n, 150);
  EXPECT_EQ(static_cast<int64_t>(Frames(id).size()), n);  // the freed slot serves again
  c2.TryCancel();
  while (r2->Read(&f)) {
  }
  r2->Finish();
}

}  // namespace
}  // namespace democap::e2e
