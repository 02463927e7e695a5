// Helpers of the end-to-end tests: a real CaptureServer on loopback with a
// real SQLite file in a fresh temporary folder, and stubs to talk to it.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include "clients/leap/leap_json.h"
#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/rpc/capture_server.h"

namespace democap::e2e {

inline std::string LeapFile(const std::string& name) {
  return std::string(DEMOCAP_SOURCE_DIR) + "/../shared/data/leap/" + name;
}

inline std::filesystem::path MakeTempDir(const std::string& tag) {
  auto base = std::filesystem::temp_directory_path();
  std::mt19937_64 rng(std::hash<std::string>{}(tag) ^ static_cast<uint64_t>(::getpid()));
  auto dir = base / ("democap-" + tag + "-" + std::to_string(rng() % 1000000000));
  std::filesystem::create_directories(dir);
  return dir;
}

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
    config.db_path = (dir_ / "democap.db").string();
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

  std::filesystem::path dir_;
  std::unique_ptr<rpc::CaptureServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<democap::v1::SessionService::Stub> sessions_;
  std::unique_ptr<democap::v1::TrackerService::Stub> tracker_;
  std::unique_ptr<democap::v1::ViewerService::Stub> viewer_;
  std::unique_ptr<democap::v1::ArchiveService::Stub> archive_;
  std::vector<democap::v1::HandAck> acks_;
};

}  // namespace democap::e2e
