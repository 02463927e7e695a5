// The whole capture path through a real server on loopback and a real
// database: tracker stream -> 50 Hz ticks -> viewers -> storage -> export. On both backends
// (backend_fixture.h): an SQLite file and a PostgreSQL database.
#include <algorithm>
#include <cmath>
#include <future>
#include <map>
#include <set>

#include "tests/e2e/backend_fixture.h"

namespace democap::e2e {
namespace {

using democap::v1::HAND_SIDE_LEFT;
using democap::v1::HAND_SIDE_RIGHT;

// The first and last tick that applied a sample, by the acks of the last Stream(); -1 if none.
std::pair<int64_t, int64_t> AppliedTicks(const std::vector<democap::v1::HandAck>& acks) {
  int64_t first = -1, last = -1;
  for (const auto& a : acks) {
    if (a.result() != democap::v1::HandAck::RESULT_APPLIED) continue;
    if (first < 0 || a.tick() < first) first = a.tick();
    last = std::max(last, a.tick());
  }
  return {first, last};
}

class CapturePath : public BackendFixture {
 protected:
  std::pair<int64_t, int64_t> AppliedTickRange() const { return AppliedTicks(acks_); }
};

// The alignment test is about ticks and storage, not the silent-tracker
// timeout (tested below): a 1 s timeout keeps a client thread stalled by a
// loaded machine from dropping the hand for a tick.
class CapturePathPatient : public BackendFixture {
 protected:
  std::pair<int64_t, int64_t> AppliedTickRange() const { return AppliedTicks(acks_); }
  void ConfigHook(rpc::ServerConfig* c) override { c->session.hand_timeout_us = 1'000'000; }
};

const democap::v1::HandState* HandOf(const democap::v1::Frame& f, democap::v1::HandSide side) {
  for (const auto& h : f.hands())
    if (h.hand().side() == side) return &h;
  return nullptr;
}

TEST_P(CapturePathPatient, PinchAtSpeedOneStoresEveryTickWithTheRightHand) {
  auto rec = leap::LoadLeapJson(LeapFile("pinch.json"));
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  auto s = NewSession();
  // Stream() returns after the server's handler, i.e. after the tick that removed the closed
  // stream's hands: the last frame has none.
  ASSERT_TRUE(Stream(s.id(), *rec).ok());
  auto ended = EndSession(s.id());
  EXPECT_EQ(ended.status(), democap::v1::SESSION_STATUS_ENDED);

  auto frames = Frames(s.id());
  ASSERT_FALSE(frames.empty());
  for (size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i].tick(), static_cast<int64_t>(i));
  EXPECT_EQ(ended.frame_count(), static_cast<int64_t>(frames.size()));

  int with_right = 0;
  int64_t first = -1, last = -1;
  for (const auto& f : frames) {
    const auto* h = HandOf(f, HAND_SIDE_RIGHT);
    if (!h) continue;
    ++with_right;
    if (first < 0) first = f.tick();
    last = f.tick();
    // The palm is the applied sample's, converted to metres, to 1 mm (identity tracker pose).
    ASSERT_LT(h->input_sequence(), rec->frames.size());
    const auto& src = rec->frames[h->input_sequence()].frame;
    const democap::v1::Hand* sh = nullptr;
    for (const auto& x : src.hands())
      if (x.side() == HAND_SIDE_RIGHT) sh = &x;
    ASSERT_NE(sh, nullptr);
    const auto& a = h->hand().palm_position_m();
    const auto& b = sh->palm_position_m();
    EXPECT_LT(std::hypot(a.x() - b.x(), a.y() - b.y(), a.z() - b.z()), 1e-3);
    // Aligned to ticks: the applied sample is younger than two ticks.
    EXPECT_LT(h->input_age_us(), 40'000) << "tick " << f.tick();
  }
  // From the tick that applied the first sample through (at least) the last applied one.
  const auto [first_applied, last_applied] = AppliedTickRange();
  EXPECT_EQ(first, first_applied);
  EXPECT_GE(last, last_applied);
  EXPECT_EQ(last - first + 1, with_right) << "the right hand's frames are consecutive";
  EXPECT_EQ(HandOf(frames.back(), HAND_SIDE_RIGHT), nullptr) << "closed stream removes the hand";

  // Every sample acked APPLIED is the one a frame shows, first in the tick
  // the ack names, and every sample a frame shows was acked APPLIED. (A tick
  // that got no new sample, as under load, shows the previous one again, so
  // frames with the hand can outnumber APPLIED acks.)
  std::map<uint64_t, int64_t> applied_tick;
  for (const auto& a : acks_)
    if (a.result() == democap::v1::HandAck::RESULT_APPLIED) applied_tick[a.sequence()] = a.tick();
  EXPECT_EQ(static_cast<size_t>(acks_.size()), rec->frames.size()) << "one ack per sample";
  std::map<uint64_t, int64_t> shown_first;
  for (const auto& f : frames)
    if (const auto* h = HandOf(f, HAND_SIDE_RIGHT))
      shown_first.emplace(h->input_sequence(), f.tick());
  EXPECT_EQ(shown_first, applied_tick);
  EXPECT_GE(applied_tick.size(), 100u) << "most ticks get a new sample";
}

TEST_P(CapturePath, Confidence2GivesLeftAndRightInEveryFrame) {
  auto rec = leap::LoadLeapJson(LeapFile("confidence2.json"));
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  auto s = NewSession();
  ASSERT_TRUE(Stream(s.id(), *rec, 2.0).ok());
  EndSession(s.id());
  auto frames = Frames(s.id());
  int tracked = 0;
  for (const auto& f : frames) {
    if (f.hands_size() == 0) continue;
    ++tracked;
    ASSERT_EQ(f.hands_size(), 2) << "tick " << f.tick();
    EXPECT_EQ(f.hands(0).hand().side(), HAND_SIDE_LEFT);
    EXPECT_EQ(f.hands(1).hand().side(), HAND_SIDE_RIGHT);
  }
  // Tracked from the tick that applied the first sample through the last applied one, without
  // a gap (the acks name those ticks; how many there are depends on the machine's pace).
  const auto [first_applied, last_applied] = AppliedTickRange();
  ASSERT_GE(first_applied, 0);
  int64_t first = -1, last = -1;
  for (const auto& f : frames) {
    if (f.hands_size() == 0) continue;
    if (first < 0) first = f.tick();
    last = f.tick();
  }
  EXPECT_EQ(first, first_applied);
  EXPECT_GE(last, last_applied);
  EXPECT_EQ(last - first + 1, tracked) << "the tracked frames are consecutive";
}

TEST_P(CapturePath, FastViewerGetsEveryTickSlowViewerIsToldWhatItMissed) {
  auto s = NewSession();
  std::promise<void> fast_subscribed, slow_subscribed;
  auto watch = [&](int delay_ms, int queue, std::vector<democap::v1::SceneUpdate>* out,
                   std::promise<void>* subscribed) {
    // The slow viewer gets a small HTTP/2 window, so that gRPC's own buffers
    // fill as they would over a slow link and the server's queue overflows.
    grpc::ChannelArguments args;
    if (delay_ms) {
      args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
      args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 8192);
    }
    auto channel =
        grpc::CreateCustomChannel(server_->address(), grpc::InsecureChannelCredentials(), args);
    auto stub = democap::v1::ViewerService::NewStub(channel);
    grpc::ClientContext ctx;
    democap::v1::SubscribeRequest req;
    req.set_session_id(s.id());
    req.set_queue_size(queue);
    auto reader = stub->Subscribe(&ctx, req);
    democap::v1::SceneUpdate u;
    while (reader->Read(&u)) {
      if (out->empty()) subscribed->set_value();
      out->push_back(u);
      // The slow viewer must be slow: what is tested is how its misses are counted.
      if (delay_ms) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    }
    if (out->empty()) subscribed->set_value();
    EXPECT_TRUE(reader->Finish().ok());
  };
  std::vector<democap::v1::SceneUpdate> fast, slow;
  std::thread a(watch, 0, 16, &fast, &fast_subscribed), b(watch, 100, 4, &slow, &slow_subscribed);
  auto rec = leap::LoadLeapJson(LeapFile("wave.json"));
  ASSERT_TRUE(rec.ok());
  // Both viewers have their first update, so both are subscribed before the hand arrives.
  fast_subscribed.get_future().wait();
  slow_subscribed.get_future().wait();
  ASSERT_TRUE(Stream(s.id(), *rec).ok());
  auto ended = EndSession(s.id());
  a.join();
  b.join();
  // Subscribed before the hand arrived, the fast viewer saw the hand arrive
  // and every tick from its first update to the final one (how many ticks
  // that is depends on the machine's pace, not on the viewer).
  ASSERT_FALSE(fast.empty());
  EXPECT_EQ(fast.front().frame().hands_size(), 0);
  EXPECT_GT(std::count_if(fast.begin(), fast.end(),
                          [](const auto& u) { return u.frame().hands_size() > 0; }),
            0);
  for (size_t i = 1; i < fast.size(); ++i)
    ASSERT_EQ(fast[i].frame().tick(), fast[i - 1].frame().tick() + 1)
        << "fast viewer missed a tick";
  EXPECT_EQ(fast.back().dropped_total(), 0);
  EXPECT_EQ(fast.back().session_status(), democap::v1::SESSION_STATUS_ENDED);
  EXPECT_EQ(fast.back().frame().tick() + 1, ended.frame_count());
  ASSERT_FALSE(slow.empty());
  const int64_t dropped = slow.back().dropped_total();
  EXPECT_GT(dropped, 0);
  int64_t since_sum = 0;
  for (const auto& u : slow) since_sum += u.dropped_since_last();
  EXPECT_EQ(since_sum, dropped);
  // Every tick the slow viewer saw was delivered or counted as dropped.
  const int64_t span = slow.back().frame().tick() - slow.front().frame().tick() + 1;
  EXPECT_EQ(static_cast<int64_t>(slow.size()) + dropped - slow.front().dropped_since_last(), span);
}

TEST_P(CapturePath, CsvHasOneRowPerFrameAndAHeaderNamingEveryColumn) {
  auto rec = leap::LoadLeapJson(LeapFile("wave.json"));
  ASSERT_TRUE(rec.ok());
  auto s = NewSession();
  ASSERT_TRUE(Stream(s.id(), *rec, 2.0).ok());
  auto ended = EndSession(s.id());
  grpc::ClientContext ctx;
  democap::v1::ExportCsvRequest req;
  req.set_session_id(s.id());
  auto reader = archive_->ExportCsv(&ctx, req);
  std::string csv;
  democap::v1::CsvChunk c;
  int64_t rows = 0;
  while (reader->Read(&c)) {
    csv += c.data();
    rows += c.rows();
  }
  ASSERT_TRUE(reader->Finish().ok());
  std::vector<std::string> lines;
  size_t pos = 0;
  while (pos < csv.size()) {
    size_t nl = csv.find('\n', pos);
    ASSERT_NE(nl, std::string::npos) << "every row ends with a newline";
    lines.push_back(csv.substr(pos, nl - pos));
    pos = nl + 1;
  }
  ASSERT_EQ(static_cast<int64_t>(lines.size()), ended.frame_count() + 1);
  EXPECT_EQ(rows, ended.frame_count());
  auto count = [](const std::string& l) { return std::count(l.begin(), l.end(), ',') + 1; };
  const auto columns = count(lines[0]);
  std::set<std::string> names;
  std::string name;
  for (char ch : lines[0] + ",") {
    if (ch == ',') {
      EXPECT_FALSE(name.empty());
      EXPECT_TRUE(names.insert(name).second) << "duplicate column " << name;
      name.clear();
    } else {
      name += ch;
    }
  }
  for (const char* col : {"time_s", "right_palm_x", "right_palm_qw", "left_index_distal_x",
                          "right_contact_thumb", "right_contact_palm"})
    EXPECT_TRUE(names.count(col)) << col;
  int right_rows = 0;
  for (size_t i = 1; i < lines.size(); ++i) {
    ASSERT_EQ(count(lines[i]), columns) << "row " << i;
    right_rows +=
        lines[i].find(",1,", lines[i].find(',', lines[i].find(',') + 1)) != std::string::npos;
  }
  EXPECT_GT(right_rows, 0);
}

TEST_P(CapturePath, SilentTrackerLosesItsHandsAfterTheTimeout) {
  auto rec = leap::LoadLeapJson(LeapFile("pinch.json"));
  ASSERT_TRUE(rec.ok());
  auto s = NewSession();
  grpc::ClientContext ctx;
  auto stream = tracker_->StreamHands(&ctx);
  auto msg = rec->frames[0].frame;
  msg.set_session_id(s.id());
  SessionWatcher watcher(channel_, s.id());
  ASSERT_TRUE(watcher.subscribed());
  ASSERT_TRUE(stream->Write(msg));
  // The stream stays open and silent; what is observed is the server dropping the hand.
  auto lost = watcher.WaitForEvent(democap::v1::EVENT_KIND_HAND_LOST);
  ASSERT_TRUE(lost) << "no HAND_LOST while the tracker was silent";
  auto ended = EndSession(s.id());
  stream->WritesDone();
  democap::v1::HandAck ack;
  while (stream->Read(&ack)) {
  }
  stream->Finish();
  const auto frames = Frames(s.id());
  for (size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i].tick(), static_cast<int64_t>(i));
  // The hand is shown from its sample's tick until the timeout and never after; every frame
  // that shows it shows a sample no older than 250 ms; the tick that dropped it started more
  // than 250 ms after the sample arrived (its age one tick earlier plus the wall time between).
  int64_t last_with_hand = -1;
  for (const auto& f : frames) {
    if (f.hands_size() == 0) continue;
    EXPECT_LE(f.hands(0).input_age_us(), 250'000) << "tick " << f.tick();
    EXPECT_EQ(f.hands(0).input_sequence(), msg.sequence());
    last_with_hand = f.tick();
  }
  ASSERT_GE(last_with_hand, 0);
  ASSERT_EQ(lost->tick(), last_with_hand + 1);
  const auto& before = frames[last_with_hand];
  const auto& at = frames[lost->tick()];
  EXPECT_GT(before.hands(0).input_age_us() + (at.wall_time_us() - before.wall_time_us()), 250'000);
  for (size_t i = lost->tick(); i < frames.size(); ++i)
    EXPECT_EQ(frames[i].hands_size(), 0) << "tick " << i;
  EXPECT_EQ(ended.frame_count(), static_cast<int64_t>(frames.size()));
}

TEST_P(CapturePath, SessionsAreListedFilteredAndEndingTwiceIsHarmless) {
  auto a = NewSession();
  auto b = NewSession();
  auto ended = EndSession(a.id());
  auto again = EndSession(a.id());
  EXPECT_EQ(again.status(), democap::v1::SESSION_STATUS_ENDED);
  EXPECT_EQ(again.frame_count(), ended.frame_count());
  democap::v1::ListSessionsRequest req;
  req.set_status(democap::v1::SESSION_STATUS_LIVE);
  democap::v1::ListSessionsResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(sessions_->ListSessions(&ctx, req, &resp).ok());
  ASSERT_EQ(resp.sessions_size(), 1);
  EXPECT_EQ(resp.sessions(0).id(), b.id());
  democap::v1::GetSessionRequest g;
  g.set_id(b.id());
  democap::v1::Session live;
  grpc::ClientContext ctx2;
  ASSERT_TRUE(sessions_->GetSession(&ctx2, g, &live).ok());
  EXPECT_EQ(live.status(), democap::v1::SESSION_STATUS_LIVE);
  EXPECT_GT(live.tick_stats().ticks(), 0);
}

DEMOCAP_ON_BOTH_BACKENDS(CapturePath);
DEMOCAP_ON_BOTH_BACKENDS(CapturePathPatient);

}  // namespace
}  // namespace democap::e2e
