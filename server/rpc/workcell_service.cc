// WorkcellService: the workcells of --workcells DIR and robot programs
// compiled for them from stored sessions (workcell paper §5; issue 12).
#include <cmath>
#include <string>

#include "server/common/input_text.h"
#include "server/core/transforms.h"
#include "server/robot/compile.h"
#include "server/robot/workcell_loader.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/robot_run.h"
#include "server/rpc/services.h"
#include "server/rpc/stored_plan.h"

namespace democap::rpc {
namespace {

namespace v1 = democap::v1;

// The chain for a viewer's forward kinematics (RobotInfo.links), with each
// link's visual meshes merged into one.
void AddChain(const robot::RobotKinematics& kin, v1::RobotInfo* r) {
  *r->mutable_base_pose() = core::ToProtoPose(kin.T_cell_base());
  *r->mutable_tcp_offset() = core::ToProtoPose(kin.T_flange_tcp());
  r->add_links()->set_name(kin.link_names().front());
  r->mutable_links(0)->set_position_index(-1);
  for (const auto& s : kin.Segments()) {
    auto* l = r->add_links();
    l->set_name(s.link);
    l->set_joint(s.joint);
    using T = robot::ChainSegment::Type;
    l->set_type(s.type == T::kRevolute    ? v1::CHAIN_JOINT_TYPE_REVOLUTE
                : s.type == T::kPrismatic ? v1::CHAIN_JOINT_TYPE_PRISMATIC
                                          : v1::CHAIN_JOINT_TYPE_FIXED);
    *l->mutable_origin() = core::ToProtoPose(s.T_parent_joint);
    core::ToProto(s.axis, l->mutable_axis());
    l->set_position_index(s.q_index);
  }
  for (const auto& m : kin.link_meshes()) {
    for (auto& l : *r->mutable_links()) {
      if (l.name() != m.link) continue;
      const auto base = static_cast<uint32_t>(l.vertices_m_size());
      for (const auto& v : m.mesh.vertices_m) core::ToProto(v, l.add_vertices_m());
      for (const auto& t : m.mesh.triangles)
        for (int k = 0; k < 3; ++k) l.add_indices(base + static_cast<uint32_t>(t[k]));
    }
  }
}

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
    AddChain(kin, r);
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

}  // namespace

Result<CompiledProgram> CompileStored(core::SessionManager* m, const robot::WorkcellCatalog& cells,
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
      [&poses](const std::string& part, int64_t tick) { return poses(part, tick); },
      stored->part_meshes, req.options());
  if (!program.ok()) return program.status();
  program->set_session_id(stored->session.id());
  program->set_assembly(stored->session.assembly());
  program->set_workcell((*cell)->spec.name());
  auto insertions = InsertionReferences(stored->plan, poses);
  return CompiledProgram{*cell, std::move(stored->plan), std::move(program).value(),
                         std::move(insertions)};
}

grpc::Status WorkcellServiceImpl::ListWorkcells(grpc::ServerContext*,
                                                const v1::ListWorkcellsRequest*,
                                                v1::ListWorkcellsResponse* out) {
  for (const auto& cell : cells_->All()) {
    v1::WorkcellInfo info = InfoOf(*cell);
    info.clear_spec();  // GetWorkcell has it and the meshes; the list stays short
    for (auto& r : *info.mutable_robot_info())
      for (auto& l : *r.mutable_links()) {
        l.clear_vertices_m();
        l.clear_indices();
      }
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

grpc::Status WorkcellServiceImpl::CompileRobotProgram(grpc::ServerContext* ctx,
                                                      const v1::CompileRobotProgramRequest* req,
                                                      v1::RobotProgram* out) {
  auto compiled = CompileStored(m_, *cells_, *req);
  if (!compiled.ok()) return ToGrpc(compiled.status());
  *out = std::move(compiled->program);
  RecordAudit(m_, *ctx, "robot-compile", req->session_id(), "workcell " + req->workcell());
  return grpc::Status::OK;
}

grpc::Status WorkcellServiceImpl::RunRobotProgram(grpc::ServerContext* ctx,
                                                  const v1::RunRobotProgramRequest* req,
                                                  v1::RobotRunReport* out) {
  auto report = RunStoredProgram(m_, *cells_, *req);
  if (!report.ok()) return ToGrpc(report.status());
  *out = std::move(report).value();
  RecordAudit(m_, *ctx, "robot-run", out->robot_run_of(), "into session " + out->session_id());
  return grpc::Status::OK;
}

}  // namespace democap::rpc
