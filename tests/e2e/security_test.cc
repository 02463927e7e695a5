// TLS and tokens with roles through a real server on loopback (issue 15,
// "Done when"): certificates made at run time by deploy/make-lab-ca.sh
// (openssl; no private key is committed), tokens minted into a tokens file.
// A viewer cannot end a session (PERMISSION_DENIED naming operator), a
// tracker token for session 3 cannot stream into 4, no token or a wrong one
// is UNAUTHENTICATED, and a client that does not trust the CA cannot connect;
// the audit lists what succeeded; delete needs admin; the database is mode 600.
#include <grpcpp/generic/generic_stub.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "clients/common/grpc_client.h"
#include "democap/v1/audit.grpc.pb.h"
#include "e2e_util.h"
#include "server/rpc/auth/tokens.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;
namespace auth = rpc::auth;
using grpc::StatusCode;

void MakeLabCa(const std::filesystem::path& dir) {
  const std::string cmd = "bash '" + std::string(DEMOCAP_SOURCE_DIR) + "/deploy/make-lab-ca.sh' '" +
                          dir.string() + "' >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    MakeLabCa(dir_ / "ca");
    MakeLabCa(dir_ / "other");  // a CA the server's certificate is not from
    tokens_file_ = (dir_ / "tokens").string();
    Mint("op", auth::Role::kOperator);
    Mint("view", auth::Role::kViewer);
    Mint("adm", auth::Role::kAdmin);
    Mint("tr3", auth::Role::kTracker, "3");
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  void Mint(const std::string& name, auth::Role role, const std::string& sessions = "*") {
    auth::TokenEntry e;
    e.name = name;
    e.role = role;
    ASSERT_TRUE(auth::ParseSessionList(sessions, &e).ok());
    auto token = auth::MintToken(&e, 20000);  // fewer rounds than the default: a quicker test
    ASSERT_TRUE(token.ok());
    ASSERT_TRUE(auth::AppendToken(tokens_file_, e).ok());
    tokens_[name] = *token;
  }
  rpc::ServerConfig Config() {
    rpc::ServerConfig c;
    c.listen = "127.0.0.1:0";
    c.db_path = (dir_ / "democap.db").string();
    c.tls_cert = (dir_ / "ca" / "server.pem").string();
    c.tls_key = (dir_ / "ca" / "server.key").string();
    c.tokens_file = tokens_file_;
    return c;
  }
  void Start(const rpc::ServerConfig& c) {
    auto s = rpc::CaptureServer::Start(c);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(s).value();
  }
  // A channel trusting `ca` ("ca" or "other"), presenting `token` and, when
  // `client_cert`, the lab's client certificate.
  std::shared_ptr<grpc::Channel> Channel(const std::string& token, const std::string& ca = "ca",
                                         bool client_cert = false) {
    client::ChannelOptions o;
    const auto d = dir_ / ca;
    const std::string err = client::LoadSecurity(
        (d / "ca.pem").string(), client_cert ? (dir_ / "ca" / "client.pem").string() : "",
        client_cert ? (dir_ / "ca" / "client.key").string() : "", token, &o);
    EXPECT_EQ(err, "");
    return client::OpenChannel(server_->address(), o);
  }
  static void Deadline(grpc::ClientContext* ctx) {
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  }
  grpc::Status Create(const std::shared_ptr<grpc::Channel>& ch, v1::Session* out) {
    v1::CreateSessionRequest req;
    req.set_operator_("security test");
    grpc::ClientContext ctx;
    Deadline(&ctx);
    return v1::SessionService::NewStub(ch)->CreateSession(&ctx, req, out);
  }
  grpc::Status End(const std::shared_ptr<grpc::Channel>& ch, const std::string& id) {
    v1::EndSessionRequest req;
    req.set_id(id);
    v1::Session out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    return v1::SessionService::NewStub(ch)->EndSession(&ctx, req, &out);
  }
  grpc::Status List(const std::shared_ptr<grpc::Channel>& ch) {
    v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    return v1::SessionService::NewStub(ch)->ListSessions(&ctx, {}, &out);
  }
  // One empty-handed sample into `session`; the stream's status and its acks.
  grpc::Status StreamOne(const std::shared_ptr<grpc::Channel>& ch, const std::string& session,
                         std::vector<v1::HandAck>* acks) {
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto stream = v1::TrackerService::NewStub(ch)->StreamHands(&ctx);
    v1::HandFrame f;
    f.set_session_id(session);
    f.set_sequence(1);
    stream->Write(f);
    stream->WritesDone();
    v1::HandAck ack;
    while (stream->Read(&ack)) acks->push_back(ack);
    return stream->Finish();
  }

  std::filesystem::path dir_;
  std::string tokens_file_;
  std::map<std::string, std::string> tokens_;
  std::unique_ptr<rpc::CaptureServer> server_;
};

TEST_F(Security, RolesAndScopesOverTls) {
  Start(Config());
  const auto op = Channel(tokens_["op"]), view = Channel(tokens_["view"]),
             tr3 = Channel(tokens_["tr3"]);
  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) {
    v1::Session s;
    auto st = Create(op, &s);
    ASSERT_TRUE(st.ok()) << client::DescribeStatus(st);
    ids.push_back(s.id());
  }
  ASSERT_EQ(ids[2], "3");
  ASSERT_EQ(ids[3], "4");

  // No token, a wrong secret, an unknown name: UNAUTHENTICATED.
  auto st = List(Channel(""));
  EXPECT_EQ(st.error_code(), StatusCode::UNAUTHENTICATED) << client::DescribeStatus(st);
  EXPECT_NE(st.error_message().find("no token"), std::string::npos) << st.error_message();
  std::string wrong = tokens_["op"];
  wrong.back() = wrong.back() == '0' ? '1' : '0';
  st = List(Channel(wrong));
  EXPECT_EQ(st.error_code(), StatusCode::UNAUTHENTICATED) << client::DescribeStatus(st);
  EXPECT_EQ(st.error_message().find(tokens_["op"].substr(3)), std::string::npos)
      << "the secret must not be echoed";
  EXPECT_EQ(List(Channel("nobody.00")).error_code(), StatusCode::UNAUTHENTICATED);

  // A viewer reads but cannot end a session: PERMISSION_DENIED naming operator.
  EXPECT_TRUE(List(view).ok());
  st = End(view, "1");
  EXPECT_EQ(st.error_code(), StatusCode::PERMISSION_DENIED) << client::DescribeStatus(st);
  EXPECT_NE(st.error_message().find("needs role operator"), std::string::npos)
      << st.error_message();
  EXPECT_NE(st.error_message().find("'view' is viewer"), std::string::npos) << st.error_message();
  v1::Session s;
  EXPECT_EQ(Create(view, &s).error_code(), StatusCode::PERMISSION_DENIED);
  // A viewer cannot stream hands.
  std::vector<v1::HandAck> acks;
  st = StreamOne(view, "3", &acks);
  EXPECT_EQ(st.error_code(), StatusCode::PERMISSION_DENIED) << client::DescribeStatus(st);
  EXPECT_NE(st.error_message().find("tracker or operator"), std::string::npos);

  // The tracker token for session 3 streams into 3 and not into 4.
  acks.clear();
  st = StreamOne(tr3, "3", &acks);
  EXPECT_TRUE(st.ok()) << client::DescribeStatus(st);
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_NE(acks[0].result(), v1::HandAck::RESULT_REJECTED) << acks[0].reason();
  acks.clear();
  st = StreamOne(tr3, "4", &acks);
  EXPECT_EQ(st.error_code(), StatusCode::PERMISSION_DENIED) << client::DescribeStatus(st);
  EXPECT_NE(st.error_message().find("'tr3' is not for this session (it has 3)"), std::string::npos)
      << st.error_message();
  EXPECT_TRUE(acks.empty());
  // ... nor read it, nor list the archive, nor end its own session.
  v1::GetSessionRequest get;
  get.set_id("4");
  grpc::ClientContext gctx;
  Deadline(&gctx);
  EXPECT_EQ(v1::SessionService::NewStub(tr3)->GetSession(&gctx, get, &s).error_code(),
            StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(List(tr3).error_code(), StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(End(tr3, "3").error_code(), StatusCode::PERMISSION_DENIED);

  // The operator ends what the viewer could not; the session 4 untouched by the tracker.
  EXPECT_TRUE(End(op, "1").ok());
  ASSERT_TRUE(server_->db().Flush().ok());
  int inputs_of_4 = 0;
  ASSERT_TRUE(server_->db().ReadInputs(4, 0, -1, [&](const auto&) { return ++inputs_of_4; }).ok());
  EXPECT_EQ(inputs_of_4, 0);
}

// The audit lists each call above that succeeded, with its token's name and
// peer, and none that was refused; delete needs admin, gives the space back.
TEST_F(Security, AuditAndDelete) {
  Start(Config());
  const auto op = Channel(tokens_["op"]), view = Channel(tokens_["view"]),
             adm = Channel(tokens_["adm"]);
  v1::Session s;
  ASSERT_TRUE(Create(op, &s).ok());
  const std::string id = s.id();
  // ~2 s of ticks: frames to delete (a session ticks whether or not hands come).
  {
    SessionWatcher w(op, id);
    ASSERT_TRUE(w.WaitForTick(100));
  }
  EXPECT_EQ(End(view, id).error_code(), StatusCode::PERMISSION_DENIED);
  ASSERT_TRUE(End(op, id).ok());
  v1::DeleteSessionRequest del;
  del.set_id(id);
  v1::DeleteSessionResponse resp;
  {
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto st = v1::SessionService::NewStub(op)->DeleteSession(&ctx, del, &resp);
    EXPECT_EQ(st.error_code(), StatusCode::PERMISSION_DENIED);
    EXPECT_NE(st.error_message().find("needs role admin"), std::string::npos) << st.error_message();
  }
  {
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto st = v1::SessionService::NewStub(adm)->DeleteSession(&ctx, del, &resp);
    ASSERT_TRUE(st.ok()) << client::DescribeStatus(st);
  }
  EXPECT_GE(resp.frames_deleted(), 100);
  EXPECT_EQ(resp.reclaim(), "incremental_vacuum");
  // ~100 small hands-only frames fit in pages that stay (tests/storage/audit_test.cc
  // measures the space given back).
  EXPECT_LE(resp.file_bytes_after(), resp.file_bytes_before());
  int frames = 0;
  ASSERT_TRUE(
      server_->db().ReadFrames(std::stoll(id), 0, -1, [&](const auto&) { return ++frames; }).ok());
  EXPECT_EQ(frames, 0);
  {  // twice: FAILED_PRECONDITION
    grpc::ClientContext ctx;
    Deadline(&ctx);
    EXPECT_EQ(v1::SessionService::NewStub(adm)->DeleteSession(&ctx, del, &resp).error_code(),
              StatusCode::FAILED_PRECONDITION);
  }

  v1::ListAuditRequest req;
  v1::ListAuditResponse audit;
  {
    grpc::ClientContext ctx;
    Deadline(&ctx);
    EXPECT_EQ(v1::AuditService::NewStub(view)->ListAudit(&ctx, req, &audit).error_code(),
              StatusCode::PERMISSION_DENIED);
  }
  grpc::ClientContext ctx;
  Deadline(&ctx);
  auto st = v1::AuditService::NewStub(adm)->ListAudit(&ctx, req, &audit);
  ASSERT_TRUE(st.ok()) << client::DescribeStatus(st);
  std::vector<std::string> seen;  // oldest first
  for (auto it = audit.entries().rbegin(); it != audit.entries().rend(); ++it) {
    seen.push_back(it->action() + " " + it->session_id() + " " + it->principal());
    EXPECT_EQ(it->peer().rfind("ipv4:127.0.0.1:", 0), 0u) << it->peer();
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"create " + id + " op", "end " + id + " op",
                                            "delete " + id + " adm"}));
}

// Session.deleted: a deleted session is left out of ListSessions unless
// include_deleted, and GetSession shows it with deleted set and 0 frames.
TEST_F(Security, DeletedSessionIsListedOnlyWhenAsked) {
  Start(Config());
  const auto op = Channel(tokens_["op"]), view = Channel(tokens_["view"]),
             adm = Channel(tokens_["adm"]);
  v1::Session gone, kept;
  ASSERT_TRUE(Create(op, &gone).ok());
  ASSERT_TRUE(Create(op, &kept).ok());
  ASSERT_TRUE(End(op, gone.id()).ok());
  ASSERT_TRUE(End(op, kept.id()).ok());
  const int64_t before_us = std::chrono::duration_cast<std::chrono::microseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count();
  {
    v1::DeleteSessionRequest del;
    del.set_id(gone.id());
    v1::DeleteSessionResponse resp;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto st = v1::SessionService::NewStub(adm)->DeleteSession(&ctx, del, &resp);
    ASSERT_TRUE(st.ok()) << client::DescribeStatus(st);
  }
  const auto list = [&](bool include_deleted) {
    v1::ListSessionsRequest req;
    req.set_include_deleted(include_deleted);
    v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    Deadline(&ctx);
    auto st = v1::SessionService::NewStub(view)->ListSessions(&ctx, req, &out);
    EXPECT_TRUE(st.ok()) << client::DescribeStatus(st);
    std::vector<std::string> seen;  // "ID deleted|-", newest first
    for (const auto& s : out.sessions())
      seen.push_back(s.id() + (s.has_deleted() ? " deleted" : " -"));
    return seen;
  };
  EXPECT_EQ(list(false), std::vector<std::string>{kept.id() + " -"});
  EXPECT_EQ(list(true), (std::vector<std::string>{kept.id() + " -", gone.id() + " deleted"}));

  v1::GetSessionRequest get;
  get.set_id(gone.id());
  v1::Session shown;
  grpc::ClientContext ctx;
  Deadline(&ctx);
  auto st = v1::SessionService::NewStub(view)->GetSession(&ctx, get, &shown);
  ASSERT_TRUE(st.ok()) << client::DescribeStatus(st);
  ASSERT_TRUE(shown.has_deleted());
  const int64_t deleted_us = shown.deleted().seconds() * 1'000'000 + shown.deleted().nanos() / 1000;
  EXPECT_GE(deleted_us, before_us);
  EXPECT_LE(deleted_us, before_us + 60'000'000);
  EXPECT_EQ(shown.frame_count(), 0);
  EXPECT_EQ(shown.status(), v1::SESSION_STATUS_ENDED);
}

TEST_F(Security, DatabaseFilesAreMode600) {
  Start(Config());
  v1::Session s;
  ASSERT_TRUE(Create(Channel(tokens_["op"]), &s).ok());
  ASSERT_TRUE(server_->db().Flush().ok());
  namespace fs = std::filesystem;
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const auto p = dir_ / (std::string("democap.db") + suffix);
    ASSERT_TRUE(fs::exists(p)) << p;
    EXPECT_EQ(fs::status(p).permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write)
        << p;
  }
}

TEST_F(Security, ClientNotTrustingTheCaFails) {
  Start(Config());
  auto st = List(Channel(tokens_["adm"], "other"));
  EXPECT_EQ(st.error_code(), StatusCode::UNAVAILABLE) << client::DescribeStatus(st);
  // Plaintext to a TLS port fails too.
  auto plain = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  EXPECT_EQ(List(plain).error_code(), StatusCode::UNAVAILABLE);
  EXPECT_TRUE(List(Channel(tokens_["adm"])).ok());
}

TEST_F(Security, MutualTlsNeedsTheClientCertificate) {
  auto c = Config();
  c.tls_client_ca = (dir_ / "ca" / "ca.pem").string();
  Start(c);
  EXPECT_EQ(List(Channel(tokens_["view"])).error_code(), StatusCode::UNAVAILABLE);
  auto st = List(Channel(tokens_["view"], "ca", /*client_cert=*/true));
  EXPECT_TRUE(st.ok()) << client::DescribeStatus(st);
}

// What SIGHUP does in democap-server (ReloadTokens): a token added to the
// file works after the reload, one removed from it is refused although it
// was verified (cached) before, and a broken file keeps the tokens in force.
TEST_F(Security, ReloadingTheTokensFileTakesEffectOnTheNextCall) {
  Start(Config());
  auto view = Channel(tokens_["view"]);
  ASSERT_TRUE(List(view).ok());
  Mint("late", auth::Role::kViewer);
  auto late = Channel(tokens_["late"]);
  EXPECT_EQ(List(late).error_code(), StatusCode::UNAUTHENTICATED);
  ASSERT_TRUE(server_->ReloadTokens().ok());
  EXPECT_TRUE(List(late).ok());
  {
    std::ifstream in(tokens_file_);
    std::string line, kept;
    while (std::getline(in, line))
      if (line.rfind("view ", 0) != 0) kept += line + "\n";
    in.close();
    std::ofstream(tokens_file_, std::ios::trunc) << kept;
  }
  ASSERT_TRUE(server_->ReloadTokens().ok());
  EXPECT_EQ(List(view).error_code(), StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(List(late).ok());
  std::ofstream(tokens_file_, std::ios::app) << "broken line\n";
  const Status bad = server_->ReloadTokens();
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find(tokens_file_), std::string::npos) << bad.message();
  EXPECT_TRUE(List(late).ok());  // the old tokens stay
}

TEST_F(Security, HealthIsOpenWithoutAToken) {
  Start(Config());
  // grpc.health.v1.HealthCheckRequest{} serializes to no bytes.
  grpc::Slice empty("");
  grpc::ByteBuffer request(&empty, 1), response;
  grpc::GenericStub generic(Channel(""));
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  Deadline(&ctx);
  auto call = generic.PrepareUnaryCall(&ctx, "/grpc.health.v1.Health/Check", request, &cq);
  call->StartCall();
  grpc::Status st;
  call->Finish(&response, &st, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  ASSERT_TRUE(cq.Next(&tag, &ok));
  EXPECT_TRUE(st.ok()) << client::DescribeStatus(st);
  // ... while every democap call needs one (above), reflection too (off with tokens).
  grpc::ClientContext rctx;
  Deadline(&rctx);
  auto r = generic.PrepareUnaryCall(
      &rctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", request, &cq);
  r->StartCall();
  r->Finish(&response, &st, reinterpret_cast<void*>(2));
  ASSERT_TRUE(cq.Next(&tag, &ok));
  EXPECT_EQ(st.error_code(), StatusCode::UNAUTHENTICATED) << client::DescribeStatus(st);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
}

TEST_F(Security, StartRefusesWhatWouldExposeTheServer) {
  auto c = Config();
  c.tls_cert.clear();
  c.tls_key.clear();
  auto s = rpc::CaptureServer::Start(c);  // tokens without TLS
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--tokens needs --tls-cert"), std::string::npos)
      << s.status().message();
  c = Config();
  c.listen = "0.0.0.0:0";
  c.tokens_file.clear();  // off loopback with TLS but no tokens
  s = rpc::CaptureServer::Start(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("needs TLS and tokens"), std::string::npos)
      << s.status().message();
  c.insecure_remote = true;  // ... unless the lab asks for it
  s = rpc::CaptureServer::Start(c);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
}

}  // namespace
}  // namespace democap::e2e
