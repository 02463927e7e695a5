// The assembly plan of a stored session, as ArchiveService.ExtractPlan and
// WorkcellService.CompileRobotProgram both build it: the session's stored
// frames, the assembly's part meshes and And/Or graph from the catalog, and
// analysis::BuildAssemblyPlan. Internal to server/rpc.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "democap/v1/plan.pb.h"
#include "democap/v1/scene.pb.h"
#include "server/analysis/assembly_plan.h"
#include "server/core/session_manager.h"
#include "server/geometry/mesh.h"

namespace democap::rpc {

struct StoredPlan {
  democap::v1::Session session;
  std::vector<democap::v1::Frame> frames;  // every stored frame, increasing ticks
  democap::v1::AssemblyPlan plan;
  // Instance -> its class's mesh from the catalog (what a robot's gross
  // motion must not hit); empty when the catalog lacks the assembly.
  std::map<std::string, geometry::TriangleMesh> part_meshes;
};

// NOT_FOUND (unknown session), FAILED_PRECONDITION (a live session; `what`
// says what needs it ended, e.g. "extracting its plan"; or an assembly whose
// content hash changed since the capture, naming both hashes, unless
// `allow_changed_assembly`), INTERNAL (a stored frame that does not parse),
// or BuildAssemblyPlan's error. Robot programs (CompileRobotProgram and
// RunRobotProgram) keep the default: a program's grasps and gross motion use
// the catalog's meshes at the stored poses, which a changed assembly would
// make wrong without a word, and their requests have no field to go on.
Result<StoredPlan> BuildStoredPlan(core::SessionManager* m, const std::string& session_id,
                                   const analysis::PlanOptions& options, const std::string& what,
                                   bool allow_changed_assembly = false);

// T_world_part of `part` in the stored frame of `tick`: NOT_FOUND naming the
// tick when no frame was stored there, or the part when the frame lacks it.
// The frames must outlive the returned function's calls.
class StoredPartPoses {
 public:
  explicit StoredPartPoses(const std::vector<democap::v1::Frame>& frames);
  Result<Eigen::Isometry3d> operator()(const std::string& part, int64_t tick) const;

 private:
  std::map<int64_t, const democap::v1::Frame*> by_tick_;
};

}  // namespace democap::rpc
