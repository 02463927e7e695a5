// two_hand_pick: the left hand picks body_lower and the right hand
// body_upper of the airplane at the same time, holds both up for 1.5 s,
// sets them down and lets go: the one situation that raises a tutorial cue
// (capture framework §II-D: two parts held together), which the synthetic
// demonstrator, one part at a time, never produces. Open loop on the
// planner's own pick motion (clients/synthetic), 110 Hz.
//   two_hand_pick ADDR SESSION
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "clients/synthetic/hand_model.h"
#include "clients/synthetic/minimum_jerk.h"
#include "clients/synthetic/planner.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"

namespace {

using democap::synthetic::Phase;
using democap::synthetic::Waypoint;
using democap::v1::HandSide;

constexpr double kRateHz = 110;

struct Arm {
  HandSide side = democap::v1::HAND_SIDE_UNSPECIFIED;
  std::vector<Waypoint> path;
  double depth_m = 0.05;
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  double start_opening = 0.07;
  democap::synthetic::HandPose warm;
  bool has_warm = false;
};

// The grip and opening of `arm` at time t along its path (held at the end).
void At(const Arm& arm, double t, Eigen::Isometry3d* grip, double* opening) {
  Eigen::Isometry3d from = arm.start;
  double o0 = arm.start_opening;
  for (const auto& wp : arm.path) {
    if (t <= wp.duration_s) {
      const double tau = t / wp.duration_s;
      *grip = democap::synthetic::MinimumJerkPose(from, wp.T_world_grip, tau);
      *opening = o0 + democap::synthetic::MinimumJerk(tau) * (wp.opening_m - o0);
      return;
    }
    t -= wp.duration_s;
    from = wp.T_world_grip;
    o0 = wp.opening_m;
  }
  *grip = from;
  *opening = o0;
}

double Duration(const Arm& arm) {
  double d = 0;
  for (const auto& wp : arm.path) d += wp.duration_s;
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: two_hand_pick ADDR SESSION\n");
    return 2;
  }
  auto channel = grpc::CreateChannel(argv[1], grpc::InsecureChannelCredentials());
  democap::v1::Assembly assembly;
  {
    democap::v1::GetAssemblyRequest req;
    req.set_name("airplane");
    grpc::ClientContext ctx;
    auto st = democap::v1::SessionService::NewStub(channel)->GetAssembly(&ctx, req, &assembly);
    if (!st.ok()) return std::fprintf(stderr, "GetAssembly: %s\n", st.error_message().c_str()), 1;
  }
  auto model = democap::synthetic::FromAssemblyProto(assembly);
  if (!model.ok()) return std::fprintf(stderr, "%s\n", model.status().message().c_str()), 1;

  std::vector<Arm> arms;
  for (const auto& [side, part_name] : {std::pair{democap::v1::HAND_SIDE_LEFT, "body_lower"},
                                        std::pair{democap::v1::HAND_SIDE_RIGHT, "body_upper"}}) {
    const auto* part = model->Part(part_name);
    if (!part) return std::fprintf(stderr, "no part %s\n", part_name), 1;
    const auto grip = democap::synthetic::PlanGrip(*part, part->T_world_initial, false);
    Arm arm;
    arm.side = side;
    arm.depth_m = grip.palm_depth_m;
    arm.start = Eigen::Isometry3d::Identity();
    arm.start.translation() =
        Eigen::Vector3d(side == democap::v1::HAND_SIDE_LEFT ? -0.12 : 0.12, 0.14, 0.12);
    const Eigen::Isometry3d T_world_grip = part->T_world_initial * grip.T_part_grip;
    arm.path = democap::synthetic::PlanPick(arm.start, T_world_grip, grip.opening_m);
    const Waypoint lift = arm.path.back();
    const double open = grip.opening_m + democap::synthetic::MotionParams{}.preshape_extra_m;
    // The pick's close waits for GRASP in the closed loop; here it dwells.
    arm.path.insert(arm.path.end() - 1, Waypoint{Phase::kHold, T_world_grip, grip.opening_m, 0.5});
    arm.path.push_back({Phase::kHold, lift.T_world_grip, grip.opening_m, 1.5});
    arm.path.push_back({Phase::kAlign, T_world_grip, grip.opening_m, 0.8});
    arm.path.push_back({Phase::kRelease, T_world_grip, open, 0.4});
    arm.path.push_back({Phase::kDepart, lift.T_world_grip, open, 0.6});
    arms.push_back(std::move(arm));
  }
  const double total = std::max(Duration(arms[0]), Duration(arms[1]));

  grpc::ClientContext ctx;
  ctx.AddMetadata("democap-session", argv[2]);
  auto stream = democap::v1::TrackerService::NewStub(channel)->StreamHands(&ctx);
  std::thread acks([&] {
    democap::v1::HandAck ack;
    while (stream->Read(&ack)) {
    }
  });
  const auto start = std::chrono::steady_clock::now();
  const int n = static_cast<int>(total * kRateHz) + 1;
  for (int i = 0; i <= n; ++i) {
    std::this_thread::sleep_until(
        start + std::chrono::microseconds(static_cast<int64_t>(1e6 * i / kRateHz)));
    democap::v1::HandFrame f;
    f.set_session_id(argv[2]);
    f.set_sequence(i);
    f.set_capture_time_us(static_cast<int64_t>(1e6 * i / kRateHz));
    for (auto& arm : arms) {
      Eigen::Isometry3d grip;
      double opening = 0;
      At(arm, i / kRateHz, &grip, &opening);
      auto s = democap::synthetic::SolvePinch(arm.side, grip, opening,
                                              arm.has_warm ? &arm.warm : nullptr, arm.depth_m);
      arm.warm = s.pose;
      arm.has_warm = true;
      auto h = democap::synthetic::BuildHand(arm.side, s.pose);
      h.set_tracker_hand_id(arm.side);
      *f.add_hands() = std::move(h);
    }
    if (!stream->Write(f)) break;
  }
  stream->WritesDone();
  acks.join();
  auto st = stream->Finish();
  if (!st.ok()) return std::fprintf(stderr, "StreamHands: %s\n", st.error_message().c_str()), 1;
  std::printf("streamed %d samples\n", n + 1);
  return 0;
}
