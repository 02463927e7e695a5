// Extraction of the robot-independent AssemblyPlan from a stored session
// (workcell paper §4–§5; DESIGN.md "Demonstration analysis"; the format,
// field by field, in docs/plan-format.md).
//
// One step per ASSEMBLED event, in event order. Per step: which mate part the
// hand carried (the one whose body was grasped just before the mate; part_b
// when neither or both were), both sub-assemblies as they were just before,
// the grasp (palm and finger contacts in the moving part's frame, from the
// GRASP event's frame), the six segments (segmentation.h), the approach and
// departure points as transforms in the local part frames, the two gross
// motions' start and goal, the four fine motions filtered (lowpass_filter.h),
// re-parameterised (arc_length.h) and compressed (key_locations.h) in their
// reference part's frame, and for a threaded mate its screwing.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/plan.pb.h"
#include "democap/v1/scene.pb.h"
#include "server/analysis/contact_points.h"
#include "server/analysis/key_locations.h"
#include "server/analysis/lowpass_filter.h"
#include "server/analysis/segmentation.h"
#include "server/assembly/and_or_graph.h"
#include "server/common/status.h"

namespace democap::analysis {

struct PlanOptions {
  double cutoff_hz = kDefaultCutoffHz;
  KeyLocationSettings keys;
  SegmentationSettings segmentation;
  int arc_length_intervals =
      1000;                      // resampling step 0.1 % of the arc length: 10 per finest key gap
  bool include_samples = false;  // FineMotion.raw and .filtered (plots, checks)
};

// What the plan takes from the assembly model, both optional.
struct PlanModel {
  // Instance name → its class's mesh in the part frame: puts each grasp
  // contact on the part's surface, where the finger's capsules come nearest
  // to it (contact_points.h). A part without a mesh (or a bad one) gets the
  // finger tip instead, on_mesh false.
  std::map<std::string, PartMesh> part_meshes;
  // Names each step's And/Or node and AND step (not owned; may be null).
  const assembly::AndOrGraph* graph = nullptr;
};

// Builds the plan from a session's frames (increasing ticks, as stored) and
// its events (empty: the events carried in the frames are used). Palm poses
// of frames where the operating hand was not tracked are interpolated from
// the nearest tracked frames. InvalidArgument for no frames, unordered ticks
// or bad options; FailedPrecondition naming the step and mate when a step's
// parts are missing from the frames or no GRASP of the moving part precedes
// its ASSEMBLED event. `model`: see PlanModel. Pure function; any thread.
Result<democap::v1::AssemblyPlan> BuildAssemblyPlan(const std::string& session_id,
                                                    const std::string& assembly,
                                                    const std::vector<democap::v1::Frame>& frames,
                                                    const std::vector<democap::v1::Event>& events,
                                                    const PlanOptions& options = {},
                                                    const PlanModel& model = {});

// JSON rendering (protobuf's canonical JSON, proto field names) and back.
Result<std::string> PlanToJson(const democap::v1::AssemblyPlan& plan);
Result<democap::v1::AssemblyPlan> PlanFromJson(const std::string& json);

// 4×4 row-major homogeneous transforms, as the plan stores them.
democap::v1::Transform4x4 ToTransform4x4(const Eigen::Isometry3d& T);
Eigen::Isometry3d FromTransform4x4(const democap::v1::Transform4x4& m);

}  // namespace democap::analysis
