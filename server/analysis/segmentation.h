// Segmentation of one assembly operation into the workcell paper's steps
// (§4: approach A, grasp A, depart, approach A to B, assemble, depart) and
// into gross and fine motion (§4, §5.2: gross motion keeps only its start
// and goal; fine motion keeps the trajectory).
//
// The rule. Inputs are the gripper (palm) trajectory of the hand that does
// the operation and the times of its grasp, of the ASSEMBLED event and of its
// release. Two distances decide fine motion:
//  - d_grasp(t) = |p(t) − p(t_grasp)|, gripper to where it grasped, in the
//    frame the part rested in before the grasp (the trajectory's frame);
//  - d_mate(t)  = |p_mate(t) − p_mate(t_assembled)|, gripper to where it
//    mated, both in the mating part's frame (so a mating part held in the
//    other hand is followed), given as `gripper_in_mate`.
// Motion is fine while the distance stays below its threshold, contiguously
// from the event it belongs to:
//  - grasp A: from the last sample before t_grasp with d_grasp ≥ r_grasp
//    (the approach point) to t_grasp;
//  - depart: from t_grasp to the first sample with d_grasp ≥ r_grasp (the
//    departure point), at the latest the approach point to B;
//  - assemble: from the last sample before t_assembled with d_mate ≥ r_mate
//    (the approach point to B), at the earliest the departure point, to the
//    release;
//  - depart: from the release to the first sample with d_mate ≥ r_mate.
// The rest is gross: approach A (start → approach point) and approach A to B
// (departure point → approach point to B). Defaults r_grasp = r_mate = 5 cm:
// the paper's example fine-motion strategy is about 4 cm long (§5.1), which
// 5 cm contains with margin; the capture framework's mate radius (1 cm) is
// well inside; a carry between a parts kit and the assembly is longer.
#pragma once

#include <string_view>
#include <vector>

#include "server/analysis/timed_pose.h"
#include "server/common/status.h"

namespace democap::analysis {

struct SegmentationSettings {
  double grasp_radius_m = 0.05;
  double mate_radius_m = 0.05;
};

enum class Step {
  kApproachA,      // gross
  kGraspA,         // fine
  kDepartA,        // fine
  kApproachAToB,   // gross
  kAssemble,       // fine
  kDepartAssembly  // fine
};
std::string_view StepName(Step step);
bool IsFine(Step step);

struct Segment {
  Step step;
  size_t begin = 0;  // sample indices into the trajectory, inclusive
  size_t end = 0;
  double begin_t_s = 0;
  double end_t_s = 0;
};

struct SegmentationInput {
  Trajectory gripper;  // the operating hand's palm, in the grasped part's rest frame (or world)
  Trajectory gripper_in_mate;  // the same samples in the mating part's frame
  double grasp_t_s = 0;
  double assembled_t_s = 0;
  double release_t_s = 0;
};

// The six segments in order, contiguous (each begins where the previous
// ends). InvalidArgument when the two trajectories differ in length or
// times, are empty, or the event times are out of order or outside them.
Result<std::vector<Segment>> SegmentOperation(const SegmentationInput& in,
                                              const SegmentationSettings& settings = {});

}  // namespace democap::analysis
