#include "server/robot/workcell_spec.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "server/common/text_proto_errors.h"
#include "server/geometry/mesh.h"

namespace democap::robot {
namespace {

namespace fs = std::filesystem;
namespace v1 = democap::v1;

std::string Num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// Finite position; a unit quaternion when one is given, identity when not.
Status CheckPose(const std::string& where, v1::Pose* p) {
  const auto& v = p->position_m();
  if (!std::isfinite(v.x()) || !std::isfinite(v.y()) || !std::isfinite(v.z()))
    return InvalidArgument(where + ".position_m: not finite");
  if (!p->has_orientation()) {
    p->mutable_orientation()->set_w(1);
    return Status::Ok();
  }
  const auto& q = p->orientation();
  const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6)
    return InvalidArgument(where + ".orientation: not a unit quaternion (norm " + Num(n) + ")");
  return Status::Ok();
}

// 0 takes `fallback`; otherwise finite and positive.
Status PositiveOr(const std::string& where, double* v, double fallback) {
  if (*v == 0) {
    *v = fallback;
    return Status::Ok();
  }
  if (!std::isfinite(*v) || *v < 0)
    return InvalidArgument(where + ": must be positive (0: " + Num(fallback) + "), not " + Num(*v));
  return Status::Ok();
}

Status FileExists(const std::string& where, const std::string& folder, const std::string& name) {
  if (name.empty()) return InvalidArgument(where + ": missing");
  std::error_code ec;
  if (!fs::is_regular_file(fs::path(folder) / name, ec))
    return InvalidArgument(where + ": file '" + name + "' not found");
  return Status::Ok();
}

Status CheckRobot(const std::string& where, const std::string& folder, const v1::WorkcellSpec& cell,
                  v1::RobotSpec* r) {
  if (r->name().empty()) return InvalidArgument(where + ".name: missing");
  DEMOCAP_RETURN_IF_ERROR(FileExists(where + ".urdf", folder, r->urdf()));
  DEMOCAP_RETURN_IF_ERROR(CheckPose(where + ".base_pose", r->mutable_base_pose()));
  if (r->flange_link().empty()) return InvalidArgument(where + ".flange_link: missing");
  DEMOCAP_RETURN_IF_ERROR(CheckPose(where + ".tcp_offset", r->mutable_tcp_offset()));
  if (!r->has_gripper())
    return InvalidArgument(where + ".gripper: missing (a robot carries the parts it assembles)");
  auto* g = r->mutable_gripper();
  if (g->kind() == v1::GRIPPER_KIND_UNSPECIFIED) g->set_kind(v1::GRIPPER_KIND_PARALLEL);
  if (!(g->stroke_m() > 0) || !std::isfinite(g->stroke_m()))
    return InvalidArgument(where + ".gripper.stroke_m: must be positive, not " +
                           Num(g->stroke_m()));
  for (auto [v, name] : {std::pair{g->finger_length_m(), "finger_length_m"},
                         std::pair{g->finger_width_m(), "finger_width_m"}})
    if (!(v >= 0) || !std::isfinite(v))
      return InvalidArgument(where + ".gripper." + name + ": must not be negative, not " + Num(v));
  for (int j = 0; j < r->home_rad_size(); ++j)
    if (!std::isfinite(r->home_rad(j)))
      return InvalidArgument(where + ".home_rad[" + std::to_string(j) + "]: not finite");
  double speed = r->max_tool_speed_m_s(), accel = r->max_tool_accel_m_s2();
  DEMOCAP_RETURN_IF_ERROR(
      PositiveOr(where + ".max_tool_speed_m_s", &speed, cell.max_tool_speed_m_s()));
  DEMOCAP_RETURN_IF_ERROR(
      PositiveOr(where + ".max_tool_accel_m_s2", &accel, cell.max_tool_accel_m_s2()));
  r->set_max_tool_speed_m_s(speed);
  r->set_max_tool_accel_m_s2(accel);
  for (int j = 0; j < r->controller_offset_rad_size(); ++j)
    if (!std::isfinite(r->controller_offset_rad(j)))
      return InvalidArgument(where + ".controller_offset_rad[" + std::to_string(j) +
                             "]: not finite");
  for (int j = 0; j < r->controller_sign_size(); ++j)
    if (r->controller_sign(j) != 1 && r->controller_sign(j) != -1)
      return InvalidArgument(where + ".controller_sign[" + std::to_string(j) +
                             "]: must be 1 or -1, not " + Num(r->controller_sign(j)));
  return Status::Ok();
}

Status CheckObstacle(const std::string& where, const std::string& folder, v1::ObstacleSpec* o) {
  if (o->name().empty()) return InvalidArgument(where + ".name: missing");
  DEMOCAP_RETURN_IF_ERROR(CheckPose(where + ".pose", o->mutable_pose()));
  switch (o->shape_case()) {
    case v1::ObstacleSpec::kBoxHalfExtentsM: {
      const auto& e = o->box_half_extents_m();
      for (double v : {e.x(), e.y(), e.z()})
        if (!(v > 0) || !std::isfinite(v))
          return InvalidArgument(where + ".box_half_extents_m: every half extent must be positive");
      return Status::Ok();
    }
    case v1::ObstacleSpec::kMesh: {
      DEMOCAP_RETURN_IF_ERROR(FileExists(where + ".mesh", folder, o->mesh()));
      auto mesh = geometry::LoadMesh((fs::path(folder) / o->mesh()).string(), 1.0);
      if (!mesh.ok())
        return Status(mesh.status().code(), where + ".mesh: " + mesh.status().message());
      return Status::Ok();
    }
    case v1::ObstacleSpec::SHAPE_NOT_SET:
      break;
  }
  return InvalidArgument(where + ": no shape (give box_half_extents_m or mesh)");
}

}  // namespace

Result<v1::WorkcellSpec> ReadWorkcellSpec(const std::string& folder) {
  const fs::path path = fs::path(folder) / kWorkcellFile;
  const std::string file = (fs::path(folder).filename() / kWorkcellFile).string();
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  v1::WorkcellSpec spec;
  google::protobuf::TextFormat::Parser parser;
  FirstTextProtoError errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text.str(), &spec))
    return InvalidArgument(file + ": " + (errors.first.empty() ? "does not parse" : errors.first));
  return spec;
}

Result<v1::WorkcellSpec> CheckWorkcellSpec(v1::WorkcellSpec spec, const std::string& folder,
                                           const std::string& file) {
  if (spec.name().empty()) spec.set_name(fs::path(folder).filename().string());
  if (spec.name().empty()) return InvalidArgument(file + ": name: missing");
  double cycle = spec.control_cycle_s(), speed = spec.max_tool_speed_m_s(),
         accel = spec.max_tool_accel_m_s2();
  DEMOCAP_RETURN_IF_ERROR(PositiveOr(file + ": control_cycle_s", &cycle, kDefaultControlCycleS));
  if (cycle > 0.1)
    return InvalidArgument(file + ": control_cycle_s: " + Num(cycle) +
                           " s is no robot's control cycle (at most 0.1 s)");
  DEMOCAP_RETURN_IF_ERROR(
      PositiveOr(file + ": max_tool_speed_m_s", &speed, kDefaultMaxToolSpeedMS));
  DEMOCAP_RETURN_IF_ERROR(
      PositiveOr(file + ": max_tool_accel_m_s2", &accel, kDefaultMaxToolAccelMS2));
  spec.set_control_cycle_s(cycle);
  spec.set_max_tool_speed_m_s(speed);
  spec.set_max_tool_accel_m_s2(accel);
  if (spec.language() == v1::PROGRAM_LANGUAGE_UNSPECIFIED)
    spec.set_language(v1::PROGRAM_LANGUAGE_JSON);
  DEMOCAP_RETURN_IF_ERROR(CheckPose(file + ": fixture_pose", spec.mutable_fixture_pose()));
  const auto& t = spec.table_half_extents_m();
  for (double v : {t.x(), t.y(), t.z()})
    if (!(v >= 0) || !std::isfinite(v))
      return InvalidArgument(file + ": table_half_extents_m: must not be negative");
  if (spec.robots_size() == 0)
    return InvalidArgument(file + ": robots: a workcell needs at least one robot");
  std::set<std::string> names;
  for (int i = 0; i < spec.robots_size(); ++i) {
    const std::string where = file + ": robots[" + std::to_string(i) + "]";
    DEMOCAP_RETURN_IF_ERROR(CheckRobot(where, folder, spec, spec.mutable_robots(i)));
    if (!names.insert(spec.robots(i).name()).second)
      return InvalidArgument(where + ".name: robot '" + spec.robots(i).name() + "' defined twice");
  }
  std::set<std::string> obstacles;
  for (int i = 0; i < spec.obstacles_size(); ++i) {
    const std::string where = file + ": obstacles[" + std::to_string(i) + "]";
    DEMOCAP_RETURN_IF_ERROR(CheckObstacle(where, folder, spec.mutable_obstacles(i)));
    if (!obstacles.insert(spec.obstacles(i).name()).second)
      return InvalidArgument(where + ".name: obstacle '" + spec.obstacles(i).name() +
                             "' defined twice");
  }
  return spec;
}

}  // namespace democap::robot
