// Helpers of the end-to-end tests: a real CaptureServer on loopback with a
// real SQLite file in a fresh temporary folder, and stubs to talk to it.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "clients/leap/leap_json.h"
#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/rpc/capture_server.h"

namespace democap::e2e {

inline std::string LeapFile(const std::string& name) {
  return std::string(DEMOCAP_SOURCE_DIR) + "/tests/data/leap/" + name;
}

inline std::filesystem::path MakeTempDir(std::string tag) {
  std::replace(tag.begin(), tag.end(), '/', '_');  // a parametrised test's name: Case/param
  auto base = std::filesystem::temp_directory_path();
  std::mt19937_64 rng(std::hash<std::string>{}(tag) ^ static_cast<uint64_t>(::getpid()));
  auto dir = base / ("democap-" + tag + "-" + std::to_string(rng() % 1000000000));
  std::filesystem::create_directories(dir);
  return dir;
}

// A viewer of one live session, for waiting on what its ticks show (an event, a tick, a
// pose) instead of sleeping. Subscribed once constructed (it has read a first update), so it
// misses nothing that happens afterwards; the server keeps up to 1024 states (20 s of ticks)
// for it between reads. Every wait is bounded by the deadline given at construction.
class SessionWatcher {
 public:
  SessionWatcher(const std::shared_ptr<grpc::Channel>& channel, const std::string& session,
                 std::chrono::seconds timeout = std::chrono::seconds(60))
      : stub_(democap::v1::ViewerService::NewStub(channel)) {
    ctx_.set_deadline(std::chrono::system_clock::now() + timeout);
    democap::v1::SubscribeRequest req;
    req.set_session_id(session);
    req.set_queue_size(1024);
    reader_ = stub_->Subscribe(&ctx_, req);
    pending_ = reader_->Read(&last_);
    open_ = pending_;
  }
  ~SessionWatcher() {
    ctx_.TryCancel();
    while (open_ && reader_->Read(&last_)) {
    }
    reader_->Finish();
  }
  SessionWatcher(const SessionWatcher&) = delete;
  SessionWatcher& operator=(const SessionWatcher&) = delete;

  bool subscribed() const { return pending_ || open_; }

  // Reads updates not yet examined until `pred` holds for one's frame and returns that frame;
  // nullopt if the stream ended (session over) or the deadline passed first.
  std::optional<democap::v1::Frame> WaitFor(
      const std::function<bool(const democap::v1::Frame&)>& pred) {
    for (;;) {
      if (!pending_ && !(open_ = open_ && reader_->Read(&last_))) return std::nullopt;
      pending_ = false;
      if (pred(last_.frame())) return last_.frame();
    }
  }
  std::optional<democap::v1::Frame> WaitForEvent(democap::v1::EventKind kind) {
    return WaitFor([kind](const democap::v1::Frame& f) {
      for (const auto& e : f.events())
        if (e.kind() == kind) return true;
      return false;
    });
  }
  std::optional<democap::v1::Frame> WaitForTick(int64_t tick) {
    return WaitFor([tick](const democap::v1::Frame& f) { return f.tick() >= tick; });
  }
  // States the server dropped for this viewer so far (a wait may have missed them).
  int64_t dropped() const { return last_.dropped_total(); }

 private:
  std::unique_ptr<democap::v1::ViewerService::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<democap::v1::SceneUpdate>> reader_;
  democap::v1::SceneUpdate last_;
  bool pending_ = false;  // last_ read but not yet examined
  bool open_ = false;
};

class ServerFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    StartServer();
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  void StartServer() {
    rpc::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.db_path = db_url_.empty() ? (dir_ / "democap.db").string() : db_url_;
    ConfigHook(&config);
    auto s = rpc::CaptureServer::Start(config);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(s).value();
    channel_ = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
    sessions_ = democap::v1::SessionService::NewStub(channel_);
    tracker_ = democap::v1::TrackerService::NewStub(channel_);
    viewer_ = democap::v1::ViewerService::NewStub(channel_);
    archive_ = democap::v1::ArchiveService::NewStub(channel_);
  }
  virtual void ConfigHook(rpc::ServerConfig*) {}

  democap::v1::Session NewSession() {
    democap::v1::CreateSessionRequest req;
    req.set_operator_("test");
    democap::v1::Session s;
    grpc::ClientContext ctx;
    auto st = sessions_->CreateSession(&ctx, req, &s);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return s;
  }
  democap::v1::Session EndSession(const std::string& id) {
    democap::v1::EndSessionRequest req;
    req.set_id(id);
    democap::v1::Session s;
    grpc::ClientContext ctx;
    auto st = sessions_->EndSession(&ctx, req, &s);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return s;
  }
  std::vector<democap::v1::Frame> Frames(const std::string& id) {
    democap::v1::GetFramesRequest req;
    req.set_session_id(id);
    grpc::ClientContext ctx;
    auto reader = archive_->GetFrames(&ctx, req);
    std::vector<democap::v1::Frame> out;
    democap::v1::Frame f;
    while (reader->Read(&f)) out.push_back(f);
    auto st = reader->Finish();
    EXPECT_TRUE(st.ok()) << st.error_message();
    return out;
  }

  // Streams a recording at its own timing (scaled by speed) and returns the
  // stream's final status. Samples get sequence = frame index.
  grpc::Status Stream(const std::string& session, const leap::LeapRecording& rec,
                      double speed = 1.0) {
    grpc::ClientContext ctx;
    auto stream = tracker_->StreamHands(&ctx);
    std::thread reader([&] {
      democap::v1::HandAck ack;
      while (stream->Read(&ack)) acks_.push_back(ack);
    });
    const auto start = std::chrono::steady_clock::now();
    for (const auto& tf : rec.frames) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<int64_t>(tf.t_us / speed)));
      auto msg = tf.frame;
      msg.set_session_id(session);
      if (!stream->Write(msg)) break;
    }
    stream->WritesDone();
    reader.join();
    return stream->Finish();
  }

  // Writes `samples` on one tracker stream, each after the ack of the one before: one sample
  // per tick however loaded the machine is, so none is superseded (a scripted hand's timing
  // is its tick count, not the wall clock's). Acks go to acks_. Returns the stream's final
  // status; by then the server has run the tick that removed the stream's hands.
  grpc::Status StreamPaced(const std::string& session,
                           const std::vector<democap::v1::HandFrame>& samples) {
    grpc::ClientContext ctx;
    ctx.AddMetadata("democap-session", session);
    auto stream = tracker_->StreamHands(&ctx);
    democap::v1::HandAck ack;
    for (const auto& f : samples) {
      if (!stream->Write(f)) break;
      bool acked = false;
      while (!acked && stream->Read(&ack)) {
        acks_.push_back(ack);
        acked = ack.sequence() == f.sequence();
      }
      if (!acked) break;
    }
    stream->WritesDone();
    while (stream->Read(&ack)) acks_.push_back(ack);
    return stream->Finish();
  }

  std::filesystem::path dir_;
  // A postgresql:// URL for the server's --db (tests/e2e/backend_fixture.h); "": an SQLite file
  // democap.db in dir_.
  std::string db_url_;
  std::unique_ptr<rpc::CaptureServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<democap::v1::SessionService::Stub> sessions_;
  std::unique_ptr<democap::v1::TrackerService::Stub> tracker_;
  std::unique_ptr<democap::v1::ViewerService::Stub> viewer_;
  std::unique_ptr<democap::v1::ArchiveService::Stub> archive_;
  std::vector<democap::v1::HandAck> acks_;
};

}  // namespace democap::e2e
