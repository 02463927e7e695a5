#include "server/robot/gross_scene.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <set>

namespace democap::robot {

Result<std::unique_ptr<GrossPlanner>> GrossPlanner::Create(const WorkcellModel& cell,
                                                           const PartMeshes& meshes,
                                                           const PartPoseAt& poses,
                                                           const GrossCompileOptions& options) {
  if (options.time_budget_s <= 0 || options.edge_resolution_rad <= 0 ||
      options.roadmap_milestones < 0 || options.roadmap_neighbours < 1) {
    return InvalidArgument(
        "gross options: time_budget_s and edge_resolution_rad must be > 0, roadmap_milestones "
        ">= 0, roadmap_neighbours >= 1");
  }
  std::unique_ptr<GrossPlanner> p(new GrossPlanner(cell, meshes, poses, options));
  p->bare_ = std::make_unique<WorkcellModel>(cell);
  p->bare_->spec.clear_obstacles();
  p->bare_->spec.clear_table_half_extents_m();
  for (size_t r = 0; r < cell.robots.size(); ++r) {
    auto w = CollisionWorld::Build(cell, static_cast<int>(r));
    if (!w.ok()) return w.status();
    auto bare = CollisionWorld::Build(*p->bare_, static_cast<int>(r));
    if (!bare.ok()) return bare.status();
    p->roadmaps_.push_back(options.roadmap_milestones > 0
                               ? CSpaceRoadmap::Build(**w, options.roadmap_milestones,
                                                      options.roadmap_neighbours,
                                                      options.seed + static_cast<uint32_t>(r))
                               : nullptr);
    if (p->roadmaps_.back()) p->checks_ += p->roadmaps_.back()->build_checks();
    p->worlds_.push_back(std::move(*w));
    p->robot_only_.push_back(std::move(*bare));
    p->travel_mm_.push_back(1e3 * EdgeCheckTravel(cell.robots[r], options.edge_resolution_rad));
  }
  return p;
}

Status GrossPlanner::SetScene(int r, const GrossMoment& now, int* parts) {
  CollisionWorld& w = *worlds_[r];
  w.ClearParts();
  w.ClearRobots();
  w.ClearCarriedPart();
  std::set<std::string> held;
  for (const auto& h : now.held) {
    for (const HeldPart& p : h) {
      if (!meshes_.count(p.name)) return InvalidArgument("part meshes: no mesh for part " + p.name);
      held.insert(p.name);
    }
  }
  *parts = 0;
  for (const auto& [name, mesh] : meshes_) {
    if (held.count(name)) continue;
    Result<Eigen::Isometry3d> T = poses_(name, now.tick);
    if (!T.ok()) {
      return Status(T.status().code(), "pose of part " + name + " at tick " +
                                           std::to_string(now.tick) + ": " + T.status().message());
    }
    w.AddPart(name, mesh, cell_.T_cell_fixture * *T);
    ++*parts;
  }
  for (size_t o = 0; o < cell_.robots.size(); ++o) {
    if (static_cast<int>(o) == r) continue;
    const RobotKinematics& other = cell_.robots[o];
    w.AddRobot(other, now.q[o], &cell_.spec.robots(static_cast<int>(o)).gripper());
    for (const HeldPart& p : now.held[o]) {
      w.AddPart(p.name, meshes_.at(p.name), other.Fk(now.q[o]) * p.T_tcp_part);
      ++*parts;
    }
  }
  Carry(w, now.held[r]);
  return Status::Ok();
}

// The held parts (a sub-assembly) as one mesh in the TCP frame.
void GrossPlanner::Carry(CollisionWorld& w, const std::vector<HeldPart>& held) const {
  w.ClearCarriedPart();
  if (held.empty()) return;
  geometry::TriangleMesh merged;
  std::string names;
  for (const HeldPart& p : held) {
    const geometry::TriangleMesh& m = meshes_.at(p.name);
    const int base = static_cast<int>(merged.vertices_m.size());
    for (const Eigen::Vector3d& v : m.vertices_m) merged.vertices_m.push_back(p.T_tcp_part * v);
    for (const Eigen::Vector3i& f : m.triangles) {
      merged.triangles.push_back(f + Eigen::Vector3i::Constant(base));
    }
    names += (names.empty() ? "" : "+") + p.name;
  }
  w.SetCarriedPart(names, merged, Eigen::Isometry3d::Identity());
}

namespace {

// Another IK solution of the TCP pose of q1 that is free in `w`, for a goal
// that touches something: the wrist flipped (q4 ± π, −q5, q6 ± π, the same
// pose for a spherical wrist, checked by FK), then IK from seeded random
// configurations. None when no such solution turns up.
std::optional<Eigen::VectorXd> FreeAlternative(CollisionWorld& w, const Eigen::VectorXd& q1,
                                               uint32_t seed) {
  const RobotKinematics& k = w.robot();
  const Eigen::Isometry3d T = k.Fk(q1);
  auto same = [&](const Eigen::VectorXd& q) {
    const Eigen::Isometry3d U = k.Fk(q);
    return (U.translation() - T.translation()).norm() < 1e-6 &&
           Eigen::AngleAxisd(U.linear().transpose() * T.linear()).angle() < 1e-6;
  };
  if (k.dof() == 6) {
    for (double s4 : {-M_PI, M_PI}) {
      for (double s6 : {-M_PI, M_PI}) {
        Eigen::VectorXd q = q1;
        q[3] += s4;
        q[4] = -q[4];
        q[5] += s6;
        if (k.WithinLimits(q) && same(q) && w.IsValid(q)) return q;
      }
    }
  }
  std::mt19937 gen(seed);
  for (int attempt = 0; attempt < 16; ++attempt) {
    Eigen::VectorXd q0(k.dof());
    for (int j = 0; j < k.dof(); ++j) {
      q0[j] = std::uniform_real_distribution<double>(k.limits()[j].lower, k.limits()[j].upper)(gen);
    }
    IkOptions io;
    io.seed = seed + static_cast<uint32_t>(attempt);
    io.time_budget_s = 0.01;
    Result<Eigen::VectorXd> q = k.Ik(T, q0, io);
    if (q.ok() && same(*q) && w.IsValid(*q)) return *q;
  }
  return std::nullopt;
}

}  // namespace

Result<std::vector<Eigen::VectorXd>> GrossPlanner::Move(int r, const Eigen::VectorXd& q0,
                                                        const Eigen::VectorXd& q1,
                                                        const GrossMotionSettings& timing,
                                                        const GrossMoment& now, std::string* note) {
  int parts = 0;
  DEMOCAP_RETURN_IF_ERROR(SetScene(r, now, &parts));
  GrossPlanOptions o;
  o.seed = options_.seed + static_cast<uint32_t>(moves_) * 101u;
  o.time_budget_s = options_.time_budget_s;
  o.edge_resolution_rad = options_.edge_resolution_rad;
  o.timing = timing;
  ++moves_;
  // A goal that touches something: another IK solution of its TCP pose.
  Eigen::VectorXd goal = q1;
  std::string alternative;
  if (const CollisionReport rep = worlds_[r]->Check(q1); rep.in_collision()) {
    if (auto alt = FreeAlternative(*worlds_[r], q1, o.seed)) {
      goal = *alt;
      alternative =
          "; goal: another IK solution of the same TCP pose (the first: " + rep.Describe() + ")";
    }
  }
  // Every control-cycle sample is checked too: an edge checked every
  // 0.02 rad can pass a thin corner between two checks (up to ~28 mm of
  // travel). A sample that touches: plan again with edges checked twice as
  // finely (fresh caches), down to 1/8 of the resolution.
  Result<GrossPath> path = FailedPrecondition("");
  int64_t sample_checks = 0;
  std::string refined;
  for (int attempt = 0;; ++attempt) {
    path = PlanGrossMotion(*worlds_[r], q0, goal, o, roadmaps_[r].get());
    if (!path.ok()) return path.status();
    checks_ += path->collision_checks;
    size_t bad = 0;
    sample_checks = 0;
    for (size_t k = 1; k + 1 < path->samples.size() && bad == 0; ++k) {
      ++sample_checks;
      if (!worlds_[r]->IsValid(path->samples[k])) bad = k;
    }
    checks_ += sample_checks;
    if (bad == 0) break;
    if (attempt == 3) {
      return FailedPrecondition(
          "gross motion: control-cycle sample " + std::to_string(bad) + " of the path planned " +
          "with edges every " + std::to_string(o.edge_resolution_rad) +
          " rad touches: " + worlds_[r]->Check(path->samples[bad]).Describe());
    }
    o.edge_resolution_rad *= 0.5;
    refined = "; replanned with edges every " + std::to_string(o.edge_resolution_rad) +
              " rad (a control-cycle sample touched)";
    DEMOCAP_RETURN_IF_ERROR(SetScene(r, now, &parts));  // drops the roadmap's caches
  }
  std::string with;
  for (size_t i = 0; i < now.held[r].size(); ++i) {
    with += (i ? "+" : "") + now.held[r][i].name;
  }
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "gross, collision-checked (C-space, FCL): %s, shortcut, %zu waypoints; links and "
                "gripper vs obstacles, table, %d parts at tick %lld%s%s, %zu other robots, self "
                "(non-adjacent links); edges every %.3f rad (<= %.1f mm travel) and every "
                "control-cycle sample; %lld checks%s%s",
                path->from_roadmap ? "lazy roadmap" : "RRTConnect", path->waypoints.size(), parts,
                static_cast<long long>(now.tick), with.empty() ? "" : ", carrying ", with.c_str(),
                cell_.robots.size() - 1, options_.edge_resolution_rad, travel_mm_[r],
                static_cast<long long>(path->collision_checks + sample_checks), alternative.c_str(),
                refined.c_str());
  *note = buf;
  return std::move(path->samples);
}

Result<int64_t> GrossPlanner::FirstContact(int r, const std::vector<Eigen::VectorXd>& samples,
                                           const GrossMoment& now, std::string* what) {
  int parts = 0;
  DEMOCAP_RETURN_IF_ERROR(SetScene(r, now, &parts));
  for (size_t k = 0; k < samples.size(); ++k) {
    if (worlds_[r]->IsValid(samples[k])) continue;
    *what = worlds_[r]->Check(samples[k]).Describe();
    return static_cast<int64_t>(k);
  }
  return int64_t{-1};
}

int64_t GrossPlanner::FirstRobotContact(int r, const std::vector<Eigen::VectorXd>& samples,
                                        const GrossMoment& now, std::string* what) {
  if (cell_.robots.size() < 2) return -1;
  CollisionWorld& w = *robot_only_[r];
  w.ClearParts();
  w.ClearRobots();
  for (size_t o = 0; o < cell_.robots.size(); ++o) {
    if (static_cast<int>(o) == r) continue;
    w.AddRobot(cell_.robots[o], now.q[o], &cell_.spec.robots(static_cast<int>(o)).gripper());
  }
  Carry(w, now.held[r]);
  for (size_t k = 0; k < samples.size(); ++k) {
    if (w.IsValid(samples[k])) continue;
    *what = w.Check(samples[k]).Describe();
    return static_cast<int64_t>(k);
  }
  return -1;
}

}  // namespace democap::robot
