// WorkcellService: the workcells of --workcells DIR and robot programs
// compiled for them from stored sessions (workcell paper §5; issue 12).
#include <cmath>
#include <string>

#include "server/common/input_text.h"
#include "server/robot/compile.h"
#include "server/robot/workcell_loader.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"
#include "server/rpc/stored_plan.h"

namespace democap::rpc {
namespace {

namespace v1 = democap::v1;

v1::WorkcellInfo InfoOf(const robot::WorkcellModel& cell) {
  v1::WorkcellInfo info;
  info.set_name(cell.spec.name());
  info.set_description(cell.spec.description());
  *info.mutable_spec() = cell.spec;
  for (size_t i = 0; i < cell.robots.size(); ++i) {
    const auto& kin = cell.robots[i];
    info.add_robots(cell.spec.robots(static_cast<int>(i)).name());
    auto* r = info.add_robot_info();
    r->set_name(cell.spec.robots(static_cast<int>(i)).name());
    for (const auto& l : kin.limits()) {
      auto* j = r->add_joints();
      j->set_name(l.joint);
      j->set_lower(l.lower);
      j->set_upper(l.upper);
      j->set_velocity(l.velocity);
      j->set_prismatic(l.prismatic);
      if (i == 0) info.add_joint_names(l.joint);
    }
  }
  return info;
}

// CompileOptions.plan as the analysis's options; INVALID_ARGUMENT naming the
// field and its range (the ranges of ExtractPlan's).
Result<analysis::PlanOptions> PlanOptionsOf(const v1::PlanSettings& p) {
  analysis::PlanOptions o;
  for (auto [v, name, lo, hi] :
       {std::tuple{p.cutoff_hz(), "cutoff_hz", 0.5, 24.9},
        std::tuple{p.max_key_spacing_fraction(), "max_key_spacing_fraction", 0.001, 1.0},
        std::tuple{p.min_key_spacing_fraction(), "min_key_spacing_fraction", 0.001, 1.0},
        std::tuple{p.straight_turn_deg(), "straight_turn_deg", 0.1, 90.0},
        std::tuple{p.grasp_radius_m(), "grasp_radius_m", 0.001, 1.0},
        std::tuple{p.mate_radius_m(), "mate_radius_m", 0.001, 1.0}})
    if (v != 0 && !(v >= lo && v <= hi))
      return InvalidArgument("options.plan." + std::string(name) + ": " + std::to_string(v) +
                             " outside [" + std::to_string(lo) + ", " + std::to_string(hi) +
                             "] (0: default)");
  if (p.arc_length_intervals() != 0 &&
      (p.arc_length_intervals() < 10 || p.arc_length_intervals() > 100000))
    return InvalidArgument(
        "options.plan.arc_length_intervals: " + std::to_string(p.arc_length_intervals()) +
        " outside [10, 100000] (0: default)");
  if (p.cutoff_hz() > 0) o.cutoff_hz = p.cutoff_hz();
  if (p.max_key_spacing_fraction() > 0) o.keys.max_spacing_fraction = p.max_key_spacing_fraction();
  if (p.min_key_spacing_fraction() > 0) o.keys.min_spacing_fraction = p.min_key_spacing_fraction();
  if (p.straight_turn_deg() > 0) o.keys.straight_turn_rad = p.straight_turn_deg() * M_PI / 180;
  if (p.grasp_radius_m() > 0) o.segmentation.grasp_radius_m = p.grasp_radius_m();
  if (p.mate_radius_m() > 0) o.segmentation.mate_radius_m = p.mate_radius_m();
  if (p.arc_length_intervals() > 0) o.arc_length_intervals = p.arc_length_intervals();
  return o;
}

Result<v1::RobotProgram> Compile(core::SessionManager* m, const robot::WorkcellCatalog& cells,
                                 const v1::CompileRobotProgramRequest& req) {
  if (req.session_id().empty()) return InvalidArgument("session_id: missing");
  if (req.workcell().empty())
    return InvalidArgument("workcell: missing (workcells: " + cells.Names() + ")");
  DEMOCAP_RETURN_IF_ERROR(CheckText(req.workcell(), "workcell"));
  auto cell = cells.Find(req.workcell());
  if (!cell.ok()) return cell.status();
  auto options = PlanOptionsOf(req.options().plan());
  if (!options.ok()) return options.status();
  auto stored = BuildStoredPlan(m, req.session_id(), *options, "compiling a robot program");
  if (!stored.ok()) return stored.status();
  const StoredPartPoses poses(stored->frames);
  auto program = robot::CompileRobotProgram(
      stored->plan, **cell,
      [&poses](const std::string& part, int64_t tick) { return poses(part, tick); }, req.options());
  if (!program.ok()) return program.status();
  program->set_session_id(stored->session.id());
  program->set_assembly(stored->session.assembly());
  program->set_workcell((*cell)->spec.name());
  return program;
}

}  // namespace

grpc::Status WorkcellServiceImpl::ListWorkcells(grpc::ServerContext*,
                                                const v1::ListWorkcellsRequest*,
                                                v1::ListWorkcellsResponse* out) {
  for (const auto& cell : cells_->All()) {
    v1::WorkcellInfo info = InfoOf(*cell);
    info.clear_spec();  // GetWorkcell has it; the list stays short
    *out->add_workcells() = std::move(info);
  }
  return grpc::Status::OK;
}

grpc::Status WorkcellServiceImpl::GetWorkcell(grpc::ServerContext*,
                                              const v1::GetWorkcellRequest* req,
                                              v1::WorkcellInfo* out) {
  if (Status t = CheckText(req->name(), "name"); !t.ok()) return ToGrpc(t);
  auto cell = cells_->Find(req->name());
  if (!cell.ok()) return ToGrpc(cell.status());
  *out = InfoOf(**cell);
  return grpc::Status::OK;
}

grpc::Status WorkcellServiceImpl::CompileRobotProgram(grpc::ServerContext*,
                                                      const v1::CompileRobotProgramRequest* req,
                                                      v1::RobotProgram* out) {
  auto program = Compile(m_, *cells_, *req);
  if (!program.ok()) return ToGrpc(program.status());
  *out = std::move(program).value();
  return grpc::Status::OK;
}

}  // namespace democap::rpc
