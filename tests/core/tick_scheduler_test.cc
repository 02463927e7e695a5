// The tick rules of docs/ARCHITECTURE.md "Threads" and "One hand sample", on a FakeClock:
// late ticks, rebasing, the hand timeout, ending, and the storage queue's refusals.
// Nothing here sleeps or reads the real clock; the only real-time waits are bounded
// waits for the worker thread to reach an observable point (a frame, a FakeClock waiter).
#include <gtest/gtest.h>
#include <stdlib.h>

#include <condition_variable>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/common/clock.h"
#include "server/core/session.h"
#include "server/core/tick_scheduler.h"
#include "storage/database.h"

namespace democap::core {
namespace {

using democap::v1::EventKind;
using democap::v1::Frame;

constexpr int64_t kT0 = 1'000'000;  // FakeClock's default start

democap::v1::Hand RightHand() {
  democap::v1::Hand h;
  h.set_side(democap::v1::HAND_SIDE_RIGHT);
  h.mutable_palm_position_m()->set_y(0.2);
  h.mutable_palm_orientation()->set_w(1);
  for (int d = 0; d < 5; ++d) {
    auto* digit = h.add_digits();
    for (int b = 0; b < 4; ++b) {
      auto* bone = digit->add_bones();
      bone->mutable_rotation()->set_w(1);
      bone->set_width_m(0.01);
    }
  }
  return h;
}

bool HasEvent(const Frame& f, EventKind kind) {
  for (const auto& e : f.events())
    if (e.kind() == kind) return true;
  return false;
}

// A database in a fresh directory, one stored session row per NewSession(), hands-only scenes.
class TickTest : public ::testing::Test {
 protected:
  void SetUp() override { Open({}); }
  void TearDown() override {
    sessions_.clear();
    db_.reset();
    std::filesystem::remove_all(dir_);
  }

  void Open(const storage::DatabaseOptions& options) {
    std::string pattern = ::testing::TempDir() + "democap_core_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr) << pattern;
    dir_ = pattern;
    auto db = storage::Database::Open(dir_ + "/t.db", options);
    ASSERT_TRUE(db.ok()) << db.status().ToString();
    db_ = std::move(db).value();
  }

  std::shared_ptr<Session> NewSession(SessionOptions options = {}) {
    auto id = db_->CreateSession({.assembly = "hands", .created_us = clock_.WallUs()});
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    SessionInfo info;
    info.id = *id;
    info.assembly = "hands";
    info.tracker_to_world.mutable_orientation()->set_w(1);
    auto model = std::make_shared<AssemblyModel>();
    model->name = "hands";
    auto s = std::make_shared<Session>(info, model, db_.get(), options, &clock_);
    sessions_.push_back(s);
    return s;
  }

  void AdvanceTo(int64_t steady_us) {
    ASSERT_GE(steady_us, clock_.SteadyUs());
    clock_.Advance(steady_us - clock_.SteadyUs());
  }

  // The frames queued so far (none is waited for).
  static std::vector<Frame> Drain(FrameQueue& q) {
    std::vector<Frame> out;
    while (auto item = q.Pop(std::chrono::milliseconds(0))) out.push_back(*item->frame);
    return out;
  }

  FakeClock clock_;
  std::string dir_;
  std::unique_ptr<storage::Database> db_;
  std::vector<std::shared_ptr<Session>> sessions_;
};

// Advances the fake clock to `t` and returns once the one worker waits for a deadline after
// `t`, i.e. has run every tick due by then.
#define ADVANCE_AND_SETTLE(t)                  \
  do {                                         \
    AdvanceTo(t);                              \
    ASSERT_TRUE(clock_.AwaitWaiters(1)) << #t; \
  } while (0)

TEST_F(TickTest, ATickIsLateWhenItStartsMoreThan2msAfterItsDeadline) {
  auto session = NewSession();
  auto q = session->Subscribe(64);
  TickScheduler scheduler(1, &clock_);
  scheduler.Add(session);                    // tick 0 due at kT0, now
  ASSERT_TRUE(clock_.AwaitWaiters(1));       // tick 0 ran; tick 1 is due at kT0 + 20 ms
  ADVANCE_AND_SETTLE(kT0 + 20'000 + 2'000);  // tick 1: 2 ms late, on the limit
  ADVANCE_AND_SETTLE(kT0 + 40'000 + 2'001);  // tick 2: 2.001 ms late
  ADVANCE_AND_SETTLE(kT0 + 60'000);          // tick 3: on time
  const auto frames = Drain(*q);
  ASSERT_EQ(frames.size(), 4u);
  const int64_t lateness[] = {0, 2'000, 2'001, 0};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(frames[i].tick(), i);
    EXPECT_EQ(frames[i].time_us(), i * kTickUs);
    EXPECT_EQ(frames[i].lateness_us(), lateness[i]) << "tick " << i;
  }
  const auto stats = session->Stats();
  EXPECT_EQ(stats.ticks(), 4);
  EXPECT_EQ(stats.late_ticks(), 1);
  EXPECT_EQ(stats.rebased(), 0);
  EXPECT_DOUBLE_EQ(stats.lateness_max_ms(), 2.001);
}

// Four sessions added at the same instant tick a quarter of a tick apart
// (each in the middle of the widest gap: +0, +10, +15, +5 ms), each on time
// by its own schedule, none before its phase.
TEST_F(TickTest, SessionsAddedTogetherAreSpreadOverTheTick) {
  std::vector<std::shared_ptr<Session>> s;
  std::vector<decltype(NewSession()->Subscribe(64))> q;
  TickScheduler scheduler(1, &clock_);
  for (int i = 0; i < 4; ++i) {
    s.push_back(NewSession());
    q.push_back(s.back()->Subscribe(64));
    scheduler.Add(s.back());
  }
  int64_t first_frame_at[4] = {-1, -1, -1, -1};
  for (int64_t t :
       {kT0, kT0 + 4'999, kT0 + 5'000, kT0 + 9'999, kT0 + 10'000, kT0 + 14'999, kT0 + 15'000}) {
    ADVANCE_AND_SETTLE(t);
    for (int i = 0; i < 4; ++i) {
      const auto frames = Drain(*q[i]);
      if (frames.empty()) continue;
      EXPECT_EQ(first_frame_at[i], -1) << "session " << i << " ticked twice by " << t;
      EXPECT_EQ(frames[0].tick(), 0);
      EXPECT_EQ(frames[0].lateness_us(), 0) << "session " << i;
      first_frame_at[i] = t;
    }
  }
  EXPECT_EQ(first_frame_at[0], kT0);
  EXPECT_EQ(first_frame_at[1], kT0 + 10'000);
  EXPECT_EQ(first_frame_at[2], kT0 + 15'000);
  EXPECT_EQ(first_frame_at[3], kT0 + 5'000);
}

TEST_F(TickTest, AWholeTickBehindMovesTheScheduleOnWithoutACatchUpBurstOrASkippedTick) {
  auto session = NewSession();
  auto q = session->Subscribe(64);
  TickScheduler scheduler(1, &clock_);
  scheduler.Add(session);
  ASSERT_TRUE(clock_.AwaitWaiters(1));
  // Tick 1 starts 39.999 ms late: after it, tick 2 (due kT0 + 40 ms) is 19.999 ms overdue,
  // less than a whole tick, so it runs at once on the old schedule: one catch-up tick.
  ADVANCE_AND_SETTLE(kT0 + 20'000 + 39'999);
  auto frames = Drain(*q);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].tick(), 2);
  EXPECT_EQ(frames[2].lateness_us(), 19'999);
  EXPECT_EQ(session->Stats().rebased(), 0);

  // Tick 3 (due kT0 + 60 ms) starts 200 ms late: ten ticks' worth of deadlines have passed.
  // After it the session is a whole tick behind, so its schedule moves to now: tick 4 runs at
  // once, on time by the new schedule, and tick 5 waits for now + 20 ms. Two ticks, not eleven.
  const int64_t jump = kT0 + 60'000 + 200'000;
  ADVANCE_AND_SETTLE(jump);
  frames = Drain(*q);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].tick(), 3);
  EXPECT_EQ(frames[0].lateness_us(), 200'000);
  EXPECT_EQ(frames[1].tick(), 4);
  EXPECT_EQ(frames[1].lateness_us(), 0);
  EXPECT_EQ(session->Stats().rebased(), 1);

  ADVANCE_AND_SETTLE(jump + 20'000 - 1);  // tick 5 is not due yet
  EXPECT_TRUE(Drain(*q).empty());
  ADVANCE_AND_SETTLE(jump + 20'000);
  frames = Drain(*q);
  ASSERT_EQ(frames.size(), 1u);
  // No tick number is skipped and session time stays tick x 20 ms, whatever the clock did.
  EXPECT_EQ(frames[0].tick(), 5);
  EXPECT_EQ(frames[0].time_us(), 5 * kTickUs);
  EXPECT_EQ(frames[0].lateness_us(), 0);
  const auto stats = session->Stats();
  EXPECT_EQ(stats.ticks(), 6);
  EXPECT_EQ(stats.rebased(), 1);
  EXPECT_EQ(stats.late_ticks(), 3);  // ticks 1, 2 and 3
}

TEST_F(TickTest, ASilentTrackerLosesItsHandsAfterTheTimeoutNotBefore) {
  auto session = NewSession();  // default options: hand_timeout_us = 250 ms
  auto acks = std::make_shared<AckQueue>();
  auto stream = session->AttachTracker(acks, "test");
  ASSERT_TRUE(stream.ok());
  democap::v1::HandFrame sample;
  sample.set_sequence(1);
  *sample.add_hands() = RightHand();
  const int64_t received = clock_.SteadyUs();
  ASSERT_TRUE(session->Submit(*stream, sample, received).ok());

  // Ticks run by hand at the clock's time: the session reads its clock for the tick's start.
  auto tick_at = [&](int64_t t) {
    AdvanceTo(t);
    auto q = session->Subscribe(4);
    EXPECT_TRUE(session->Tick(t));
    session->Unsubscribe(q);
    auto item = q->Pop(std::chrono::milliseconds(0));
    EXPECT_TRUE(item);
    return item ? *item->frame : Frame();
  };
  Frame f = tick_at(received);
  ASSERT_EQ(f.hands_size(), 1);
  EXPECT_TRUE(HasEvent(f, democap::v1::EVENT_KIND_HAND_FOUND));
  EXPECT_EQ(f.hands(0).input_sequence(), 1u);

  f = tick_at(received + 249'000);
  ASSERT_EQ(f.hands_size(), 1) << "silent for 249 ms: the hand stays";
  EXPECT_EQ(f.hands(0).input_age_us(), 249'000);
  f = tick_at(received + 250'000);
  EXPECT_EQ(f.hands_size(), 1) << "silent for exactly 250 ms: the rule is 'more than'";
  EXPECT_FALSE(HasEvent(f, democap::v1::EVENT_KIND_HAND_LOST));
  f = tick_at(received + 251'000);
  EXPECT_EQ(f.hands_size(), 0) << "silent for 251 ms: the hand is gone";
  EXPECT_TRUE(HasEvent(f, democap::v1::EVENT_KIND_HAND_LOST));

  // The stream's next sample brings the hand back.
  sample.set_sequence(2);
  ASSERT_TRUE(session->Submit(*stream, sample, received + 260'000).ok());
  f = tick_at(received + 260'000);
  ASSERT_EQ(f.hands_size(), 1);
  EXPECT_EQ(f.hands(0).input_sequence(), 2u);
  EXPECT_TRUE(HasEvent(f, democap::v1::EVENT_KIND_HAND_FOUND));
}

TEST_F(TickTest, ATimeoutOptionOtherThanTheDefaultIsTheOneApplied) {
  SessionOptions options;
  options.hand_timeout_us = 40'000;
  auto session = NewSession(options);
  auto stream = session->AttachTracker(std::make_shared<AckQueue>(), "test");
  ASSERT_TRUE(stream.ok());
  democap::v1::HandFrame sample;
  *sample.add_hands() = RightHand();
  ASSERT_TRUE(session->Submit(*stream, sample, clock_.SteadyUs()).ok());
  auto q = session->Subscribe(8);
  const int64_t t = clock_.SteadyUs();
  for (int64_t dt : {0, 40'000, 40'001}) {
    AdvanceTo(t + dt);
    ASSERT_TRUE(session->Tick(t + dt));
  }
  const auto frames = Drain(*q);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1].hands_size(), 1);
  EXPECT_EQ(frames[2].hands_size(), 0);
}

TEST_F(TickTest, EndingRunsOneFinalTickAndNoTickAfterIt) {
  auto session = NewSession();
  auto witness = NewSession();  // stays live: once the worker waits for it, it has run all due
  auto q = session->Subscribe(64);
  TickScheduler scheduler(1, &clock_);
  scheduler.Add(session);
  scheduler.Add(witness);
  ASSERT_TRUE(clock_.AwaitWaiters(1));
  ADVANCE_AND_SETTLE(kT0 + 20'000);
  EXPECT_EQ(Drain(*q).size(), 2u);

  session->RequestEnd(storage::SessionStatus::kEnded);
  EXPECT_FALSE(session->finished()) << "the final tick is the next one, not a synchronous end";
  EXPECT_EQ(session->AttachTracker(std::make_shared<AckQueue>(), "late").status().code(),
            Code::kFailedPrecondition);
  ADVANCE_AND_SETTLE(kT0 + 40'000);
  session->WaitFinished();
  auto frames = Drain(*q);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].tick(), 2);
  EXPECT_TRUE(HasEvent(frames[0], democap::v1::EVENT_KIND_SESSION_ENDED));
  EXPECT_TRUE(q->closed_and_empty());
  EXPECT_EQ(scheduler.scheduled(), 1u);  // the witness only

  for (int i = 3; i < 10; ++i) ADVANCE_AND_SETTLE(kT0 + i * 20'000);
  EXPECT_EQ(session->Stats().ticks(), 3);
  EXPECT_EQ(witness->Stats().ticks(), 9);  // due half a tick after the session's: 10, 30 ... 170 ms
  EXPECT_EQ(session->final_status(), storage::SessionStatus::kEnded);
  // A viewer that subscribes after the end gets a closed queue at once.
  EXPECT_TRUE(session->Subscribe(4)->closed_and_empty());
}

TEST(FakeClock, WakesAWaiterOnAdvanceAndOnlyCountsWaitersWithAFutureDeadline) {
  FakeClock clock(100);
  EXPECT_EQ(clock.SteadyUs(), 100);
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread waiter([&] {
    std::unique_lock lock(mu);
    while (clock.SteadyUs() < 150) clock.WaitUntil(lock, cv, 150);
    done = true;
  });
  ASSERT_TRUE(clock.AwaitWaiters(1));
  clock.Advance(49);
  ASSERT_TRUE(clock.AwaitWaiters(1));  // woken, re-checked, waiting again
  {
    std::lock_guard lock(mu);
    EXPECT_FALSE(done);
  }
  clock.Advance(1);
  waiter.join();
  EXPECT_TRUE(done);
  EXPECT_FALSE(clock.AwaitWaiters(1, std::chrono::milliseconds(0)));
  EXPECT_EQ(clock.WallUs() - clock.SteadyUs(), FakeClock().WallUs() - FakeClock().SteadyUs());
}

class RefusingStorageTest : public TickTest {
 protected:
  // A one-byte queue budget: the writer refuses every record (Database::Enqueue* false).
  void SetUp() override { Open({.max_queued_bytes = 1}); }
};

TEST_F(RefusingStorageTest, RecordsTheQueueRefusesAreCountedInTheTickStats) {
  auto session = NewSession();
  auto stream = session->AttachTracker(std::make_shared<AckQueue>(), "test");
  ASSERT_TRUE(stream.ok());
  democap::v1::HandFrame sample;
  sample.set_sequence(7);
  *sample.add_hands() = RightHand();
  ASSERT_TRUE(session->Submit(*stream, sample, clock_.SteadyUs()).ok());
  // Tick 0: a frame, one input and three events (SESSION_STARTED, TRACKER_CONNECTED,
  // HAND_FOUND); tick 1: a frame only.
  ASSERT_TRUE(session->Tick(clock_.SteadyUs()));
  clock_.Advance(kTickUs);
  ASSERT_TRUE(session->Tick(clock_.SteadyUs()));
  const auto stats = session->Stats();
  EXPECT_EQ(stats.frames_dropped(), 2);
  EXPECT_EQ(stats.inputs_dropped(), 1);
  EXPECT_EQ(stats.events_dropped(), 3);
  const auto w = db_->writer_stats();
  EXPECT_EQ(w.frames_rejected, 2);
  EXPECT_EQ(w.inputs_rejected, 1);
  EXPECT_EQ(w.events_rejected, 3);
  // Shown to a user by GetSession of a live session.
  EXPECT_EQ(session->Describe().tick_stats().inputs_dropped(), 1);
}

}  // namespace
}  // namespace democap::core
