// The demonstration run behind RunDemonstration (demonstrator.h), in two
// files: demonstrator.cc opens the streams and moves the hands along
// waypoints, closing the loop on the live state (the tracker stream, the
// minimum-jerk motion, the waits and their time-outs); demonstrator_tasks.cc
// performs the assembly with it (pick, carry, place, insert, drive with the
// screwdriver, the step loop). Internal to clients/synthetic.
#pragma once

#include <grpcpp/grpcpp.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "clients/synthetic/demonstrator.h"
#include "clients/synthetic/hand_model.h"
#include "clients/synthetic/live_state.h"
#include "clients/synthetic/planner.h"
#include "clients/synthetic/tremor.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"

namespace democap::synthetic::internal {

// One synthetic hand and where it is going.
struct Arm {
  democap::v1::HandSide side;
  Eigen::Isometry3d grip;  // world
  double opening;
  HandPose warm;
  bool has_warm = false;
  Eigen::Vector3d last_palm = Eigen::Vector3d::Zero();
  Tremor tremor;
  double depth_m = 0.05;  // palm centre above the tips
  // While letting go the palm stays where it is and only the fingers open,
  // as a person's hand does (the pinch solver would otherwise move the palm
  // to keep the tips centred on the grip, dragging the held part with it).
  std::optional<Eigen::Vector3d> fixed_palm;                 // world, while releasing
  Eigen::Vector3d palm_shift = Eigen::Vector3d::Zero();      // fixed_palm - solved palm
  Eigen::Vector3d released_shift = Eigen::Vector3d::Zero();  // the grip's, by the last release
  // With a hand mapping: the tracked palm last sent (world), which differs
  // from the virtual one the grip plans (demonstrator_mapping.cc).
  bool has_tracked = false;
  Eigen::Vector3d last_tracked = Eigen::Vector3d::Zero();
  // A release that does not come free straightens the thumb and index (0:
  // the pinch, 1: flat): opening the pinch wider only parts the tips, and a
  // knuckle resting on the part's side keeps it grasped (docs/synthetic.md).
  double release_flatten = 0;
};

// One demonstration; Go() once. Its thread streams the samples; two more
// read the acks and the Subscribe stream while it runs.
class Run {
 public:
  using Clock = std::chrono::steady_clock;

  Run(const std::shared_ptr<grpc::Channel>& channel, const DemoOptions& o)
      : channel_(channel), o_(o) {}

  Result<DemoReport> Go();

 private:
  // demonstrator.cc: streams and motion.
  Arm MakeArm(democap::v1::HandSide side, uint64_t salt);
  static Eigen::Vector3d Home(democap::v1::HandSide side);
  void Log(const std::string& line);
  // One tracker sample of every arm at its current grip, on the rate's clock.
  void Emit();
  bool Waited(const Arm& arm, const Mate& m, Wait w) const;
  Status Execute(Arm& arm, const Mate& m, const std::vector<Waypoint>& path);
  // One waypoint; a release keeps the palm still while the fingers open,
  // and hands the grip on where the fingers ended up.
  Status Step(Arm& arm, const Mate& m, const Waypoint& wp);
  // Moves to the waypoint, then emits until its wait holds; the time-out
  // names the step and what the live state shows.
  Status Move(Arm& arm, const Mate& m, const Waypoint& wp);
  // For a timed-out wait: how far part_b is from its goal, or how the tool
  // sits on the bolt's head ("; ..."); "" when neither applies.
  std::string StuckDetail(const Arm& arm, const Mate& m, Wait wait) const;
  // "advance A of L mm; the T's tip is D mm from the head, X deg off its
  // axis, held" for mate `m` driven by `tool`.
  std::string ToolOnHead(const Arm& arm, const Mate& m, const PartGeometry& tool) const;
  // The part's pose as the server shows it (its initial pose before that).
  Eigen::Isometry3d Observed(const std::string& part) const;
  // Where the mate wants part_b, from part_a as observed.
  Eigen::Isometry3d GoalOfB(const Mate& m) const;
  Arm& ChooseArm(const Eigen::Isometry3d& T_world_b);

  // demonstrator_mapping.cc: a session with a hand mapping
  // (docs/hand-mapping.md). The tracked palm to send for the virtual palm
  // wanted at `desired` (world): in position mode through the last frame's
  // tracked/virtual pair, in velocity mode the displacement from the
  // neutral point whose velocity closes the gap in ~0.25 s; at most 1 m/s.
  Eigen::Vector3d TrackedPalm(Arm& arm, const Eigen::Vector3d& desired);
  // The override of `arm`'s hand (UNSPECIFIED: the server's rule), by
  // SessionService.SetHandMapping.
  Status SetMode(const Arm& arm, democap::v1::HandControlMode mode);
  // A long move (more than kLongMoveM) in velocity mode: the override set,
  // the path slowed to 80 % of the mapping's top speed, then held until the
  // virtual palm is within 2 mm of the path's end, the override cleared.
  bool IsLongMove(const Eigen::Isometry3d& from, const Waypoint& wp) const;
  double LongMoveDuration(const Eigen::Isometry3d& from, const Waypoint& wp) const;
  Status Settle(Arm& arm, const Mate& m, const Waypoint& wp);

  // demonstrator_tasks.cc: the assembly.
  Result<Grip> Pick(Arm& arm, const Mate& m, const MotionParams& p);
  Status Insert(Arm& arm, const Mate& m, const Eigen::Isometry3d& entry_grip, double opening);
  Status DriveWithTool(Arm& arm, const Mate& m, const PartGeometry& tool, const MotionParams& p);
  Status Perform();

  std::shared_ptr<grpc::Channel> channel_;
  DemoOptions o_;
  std::unique_ptr<democap::v1::SessionService::Stub> sessions_;
  std::optional<democap::v1::HandMapping> mapping_;  // the session's, as last set
  PlanModel model_;
  DemoReport report_;
  LiveState live_;
  std::vector<Arm> arms_;
  Eigen::Isometry3d T_tracker_world_ = Eigen::Isometry3d::Identity();
  std::unique_ptr<grpc::ClientReaderWriter<democap::v1::HandFrame, democap::v1::HandAck>> stream_;
  std::mutex ack_mu_;  // guards report_.rejected and first_rejection while streaming
  Clock::time_point start_;
  uint64_t frame_ = 0;
  bool ok_stream_ = true;
};

}  // namespace democap::synthetic::internal
