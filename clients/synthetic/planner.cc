#include "clients/synthetic/planner.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "server/core/transforms.h"

namespace democap::synthetic {
namespace {

Eigen::Isometry3d Raised(const Eigen::Isometry3d& T, double dy) {
  Eigen::Isometry3d out = T;
  out.translation().y() += dy;
  return out;
}

double TravelTime(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double speed_m_s,
                  double min_s) {
  const double angle = Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
  // Minimum jerk's peak speed is 1.875 × its mean; ~1 rad/s of wrist turn.
  return std::max({min_s, (b.translation() - a.translation()).norm() / speed_m_s, angle / 1.5});
}

// Union-find over instance names for the sub-assemblies.
struct Groups {
  std::map<std::string, std::string> parent;
  std::string Find(const std::string& x) {
    auto it = parent.find(x);
    if (it == parent.end() || it->second == x) return x;
    return it->second = Find(it->second);
  }
  void Join(const std::string& a, const std::string& b) { parent[Find(a)] = Find(b); }
};

}  // namespace

const PartGeometry* PlanModel::Part(const std::string& n) const {
  for (const auto& p : parts)
    if (p.name == n) return &p;
  return nullptr;
}

const PartGeometry* PlanModel::Tool() const {
  for (const auto& p : parts)
    if (p.tool) return &p;
  return nullptr;
}

const Mate* PlanModel::FindMate(const std::string& n) const {
  for (const auto& m : mates)
    if (m.name == n) return &m;
  return nullptr;
}

Result<PlanModel> FromAssemblyProto(const democap::v1::Assembly& a) {
  PlanModel model;
  model.name = a.name();
  std::map<std::string, const democap::v1::PartClass*> classes;
  for (const auto& c : a.classes()) classes[c.name()] = &c;
  for (const auto& inst : a.instances()) {
    auto it = classes.find(inst.part_class());
    if (it == classes.end())
      return InvalidArgument("instances." + inst.name() + ".part_class: unknown class '" +
                             inst.part_class() + "'");
    const auto& cls = *it->second;
    if (cls.vertices_m().empty())
      return InvalidArgument("classes." + cls.name() +
                             ".vertices_m: empty (GetAssembly without meshes?)");
    PartGeometry p;
    p.name = inst.name();
    p.part_class = cls.name();
    p.tool = cls.tool();
    p.ratchet = cls.ratchet();
    p.tool_tip_m = Eigen::Vector3d(cls.tool_tip().position_m().x(), cls.tool_tip().position_m().y(),
                                   cls.tool_tip().position_m().z());
    p.drive_m = Eigen::Vector3d(cls.drive_m().x(), cls.drive_m().y(), cls.drive_m().z());
    for (const auto& v : cls.vertices_m()) p.vertices_m.emplace_back(v.x(), v.y(), v.z());
    p.indices.assign(cls.indices().begin(), cls.indices().end());
    p.T_world_initial = core::ToEigen(inst.initial_pose());
    p.lo_m = Eigen::Vector3d::Constant(1e9);
    p.hi_m = -p.lo_m;
    for (const auto& v : cls.vertices_m()) {
      const Eigen::Vector3d x(v.x(), v.y(), v.z());
      p.lo_m = p.lo_m.cwiseMin(x);
      p.hi_m = p.hi_m.cwiseMax(x);
    }
    model.parts.push_back(std::move(p));
  }
  for (const auto& mi : a.mate_info()) {
    if (!model.Part(mi.part_a()))
      return InvalidArgument("mate_info." + mi.name() + ".part_a: unknown instance");
    if (!model.Part(mi.part_b()))
      return InvalidArgument("mate_info." + mi.name() + ".part_b: unknown instance");
    Mate m;
    m.name = mi.name();
    m.part_a = mi.part_a();
    m.part_b = mi.part_b();
    m.T_a_b = core::ToEigen(mi.b_in_a());
    m.threaded = mi.threaded();
    m.pitch_m = mi.pitch_m();
    m.thread_length_m = mi.thread_length_m();
    if (mi.radius_m() > 0) m.radius_m = mi.radius_m();
    m.after.assign(mi.after().begin(), mi.after().end());
    model.mates.push_back(std::move(m));
  }
  return model;
}

Status CheckOrder(const PlanModel& model, const std::vector<std::string>& order) {
  Groups g;
  std::set<std::string> done;
  for (size_t i = 0; i < order.size(); ++i) {
    const std::string where = "order[" + std::to_string(i) + "] '" + order[i] + "'";
    const Mate* m = model.FindMate(order[i]);
    if (!m) return InvalidArgument(where + ": no such mate in assembly " + model.name);
    if (done.count(m->name)) return InvalidArgument(where + ": given twice");
    for (const auto& a : m->after)
      if (!done.count(a)) return InvalidArgument(where + ": must come after mate '" + a + "'");
    if (g.Find(m->part_a) == g.Find(m->part_b))
      return InvalidArgument(where + ": " + m->part_a + " and " + m->part_b +
                             " are already one sub-assembly");
    g.Join(m->part_a, m->part_b);
    done.insert(m->name);
  }
  return Status::Ok();
}

Result<std::vector<std::string>> PlanOrder(const PlanModel& model, const OrderRequest& req) {
  if (!req.given.empty()) {
    if (req.unchecked) {
      for (size_t i = 0; i < req.given.size(); ++i)
        if (!model.FindMate(req.given[i]))
          return InvalidArgument("order[" + std::to_string(i) + "] '" + req.given[i] +
                                 "': no such mate in assembly " + model.name);
      return req.given;
    }
    DEMOCAP_RETURN_IF_ERROR(CheckOrder(model, req.given));
    return req.given;
  }
  std::mt19937_64 rng(req.seed);
  Groups g;
  std::set<std::string> done;  // mates made or implied
  std::vector<std::string> order;
  for (;;) {
    std::vector<const Mate*> ready;
    for (const auto& m : model.mates) {
      if (done.count(m.name)) continue;
      if (g.Find(m.part_a) == g.Find(m.part_b)) {
        done.insert(m.name);  // closed by other mates: holds already
        continue;
      }
      if (std::all_of(m.after.begin(), m.after.end(),
                      [&](const std::string& a) { return done.count(a) > 0; }))
        ready.push_back(&m);
    }
    if (ready.empty()) break;
    const Mate* next = ready.front();
    if (req.random) next = ready[std::uniform_int_distribution<size_t>(0, ready.size() - 1)(rng)];
    order.push_back(next->name);
    done.insert(next->name);
    g.Join(next->part_a, next->part_b);
  }
  for (const auto& m : model.mates)
    if (!done.count(m.name))
      return InvalidArgument("mate '" + m.name +
                             "': its precedence can never be met (a cycle in `after`?)");
  return order;
}

Grip PlanGrip(const PartGeometry& part, const Eigen::Isometry3d& T_world_part, bool threaded,
              const std::vector<Eigen::AlignedBox3d>& obstacles) {
  const Eigen::Vector3d ext = part.hi_m - part.lo_m;
  const Eigen::Matrix3d& R = T_world_part.rotation();
  // The class axis nearest the vertical, and which of its ends is down.
  int up = 1;
  for (int k = 0; k < 3; ++k)
    if (std::abs(R(1, k)) > std::abs(R(1, up))) up = k;
  const bool up_positive = R(1, up) > 0;
  Grip g;
  Eigen::Vector3d c = (part.lo_m + part.hi_m) / 2;
  Eigen::Vector3d axis;  // the pinch axis, world
  const bool lying_bolt = threaded && std::abs(R(1, 1)) < 0.7;
  if (lying_bolt) {
    // A bolt on its side: by the head, across its axis, horizontally.
    axis = Eigen::Vector3d::UnitY().cross(R.col(1));
    g.opening_m = std::max(ext.x() - 0.001, 0.0);
    c.y() = part.hi_m.y() - 0.002;
  } else {
    // Of the two class axes that lie horizontal, pinch across the narrower.
    const int a = (up + 1) % 3, b = (up + 2) % 3;
    const int across = ext[a] < ext[b] ? a : b;
    axis = R.col(across);
    g.opening_m = std::max(ext[across] - 0.001, 0.0);
    // Low on the part, 4 mm up (or its middle if thinner); a bolt by its head
    // (the 2 mm below its top in the part's frame).
    const double rise = std::min(ext[up] / 2, 0.004);
    c[up] = up_positive ? part.lo_m[up] + rise : part.hi_m[up] - rise;
    if (threaded) c.y() = part.hi_m.y() - 0.002;
    if (!obstacles.empty() && !threaded && !part.tool) {
      const int along = across == a ? b : a;
      const double mid = (part.lo_m[along] + part.hi_m[along]) / 2;
      for (double f : {0.0, 0.15, -0.15, 0.25, -0.25, 0.33, -0.33, 0.4, -0.4, 0.45, -0.45}) {
        const double at = mid + f * ext[along];
        Eigen::AlignedBox3d slab;
        slab.min()[along] = at - 0.03;
        slab.max()[along] = at + 0.03;
        slab.min()[across] = part.lo_m[across] - 0.02;
        slab.max()[across] = part.hi_m[across] + 0.02;
        slab.min()[up] = up_positive ? c[up] - 0.01 : -1e9;
        slab.max()[up] = up_positive ? 1e9 : c[up] + 0.01;
        if (std::any_of(obstacles.begin(), obstacles.end(),
                        [&](const Eigen::AlignedBox3d& o) { return o.intersects(slab); }))
          continue;
        c[along] = at;
        // The part's width across the pinch there, at the grip's height: the
        // mesh sliced by the plane `along = at`, then by the line `up = c[up]`.
        double lo = 1e9, hi = -1e9;
        const auto& V = part.vertices_m;
        for (size_t t = 0; t + 2 < part.indices.size(); t += 3) {
          std::vector<Eigen::Vector3d> cut;
          for (int e = 0; e < 3; ++e) {
            const uint32_t i = part.indices[t + e], j = part.indices[t + (e + 1) % 3];
            if (i >= V.size() || j >= V.size()) continue;
            const double di = V[i][along] - at, dj = V[j][along] - at;
            if ((di < 0) == (dj < 0) || di == dj) continue;
            cut.push_back(V[i] + (V[j] - V[i]) * (di / (di - dj)));
          }
          if (cut.size() != 2) continue;
          const double ui = cut[0][up] - c[up], uj = cut[1][up] - c[up];
          if ((ui < 0) == (uj < 0) || ui == uj) continue;
          const double x = cut[0][across] + (cut[1][across] - cut[0][across]) * (ui / (ui - uj));
          lo = std::min(lo, x);
          hi = std::max(hi, x);
        }
        if (hi > lo) {
          g.opening_m = std::max(hi - lo - 0.001, 0.0);
          c[across] = (lo + hi) / 2;  // a tapered part's section is off its centre
        }
        break;
      }
    }
    // A tool by the end of its handle (class +y), 15 mm in, at the height
    // of its axis, where a handle lying on a flat is widest: held there, the
    // hand stays well above the work while the tip is on a bolt.
    if (part.tool) {
      c[up] = (part.lo_m[up] + part.hi_m[up]) / 2;
      c.y() = part.hi_m.y() - 0.015;
    }
  }
  axis.y() = 0;
  if (axis.norm() < 1e-6) axis = Eigen::Vector3d::UnitX();
  double yaw = std::atan2(-axis.z(), axis.x());
  // The pinch axis has no sign: keep the fingers pointing away (-z).
  if (yaw > M_PI / 2) yaw -= M_PI;
  if (yaw < -M_PI / 2) yaw += M_PI;
  Eigen::Isometry3d T_world_grip = Eigen::Isometry3d::Identity();
  T_world_grip.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T_world_grip.translation() = T_world_part * c;
  g.T_part_grip = T_world_part.inverse() * T_world_grip;
  double top = -1e9;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner((k & 1) ? part.hi_m.x() : part.lo_m.x(),
                                 (k & 2) ? part.hi_m.y() : part.lo_m.y(),
                                 (k & 4) ? part.hi_m.z() : part.lo_m.z());
    top = std::max(top, (T_world_part * corner).y());
  }
  g.palm_depth_m = std::max(0.05, top - T_world_grip.translation().y() + 0.012 + 0.008);
  return g;
}

bool NeedsRegrasp(const Eigen::Isometry3d& T_world_part, const Eigen::Isometry3d& T_world_goal) {
  const Eigen::Vector3d y0 = T_world_part.rotation().col(1), y1 = T_world_goal.rotation().col(1);
  return y0.dot(y1) < 0;
}

const char* PhaseName(Phase phase) {
  switch (phase) {
    case Phase::kApproach:
      return "approach";
    case Phase::kPreshape:
      return "preshape";
    case Phase::kClose:
      return "grasp";
    case Phase::kLift:
      return "lift";
    case Phase::kCarry:
      return "carry";
    case Phase::kAlign:
      return "align";
    case Phase::kRelease:
      return "release";
    case Phase::kDepart:
      return "depart";
    case Phase::kInsert:
      return "insert";
    case Phase::kTurn:
      return "turn";
    case Phase::kOpen:
      return "open";
    case Phase::kTurnBack:
      return "turn back";
    case Phase::kHold:
      return "hold";
  }
  return "?";
}

std::vector<Waypoint> PlanPick(const Eigen::Isometry3d& now, const Eigen::Isometry3d& grip,
                               double opening, const MotionParams& p) {
  const double open = opening + p.preshape_extra_m;
  const Eigen::Isometry3d above = Raised(grip, p.clearance_m);
  return {
      {Phase::kApproach, above, open, TravelTime(now, above, p.speed_m_s, 0.6)},
      {Phase::kPreshape, grip, open, 0.6},
      {Phase::kClose, grip, opening, 0.3, Wait::kGrasp},
      {Phase::kLift, above, opening, 0.6},
  };
}

std::vector<Waypoint> PlanCarry(const Eigen::Isometry3d& now, const Eigen::Isometry3d& goal,
                                double opening, const MotionParams& p) {
  Eigen::Isometry3d hover = Raised(goal, p.clearance_m);
  hover.translation().y() = std::max(hover.translation().y(), now.translation().y());
  return {{Phase::kCarry, hover, opening, TravelTime(now, hover, p.speed_m_s, 0.8)}};
}

std::vector<Waypoint> PlanPlace(const Eigen::Isometry3d& goal, double opening, bool keep_closed,
                                const MotionParams& p) {
  const Eigen::Isometry3d low = Raised(goal, keep_closed ? 0 : p.set_down_m);
  std::vector<Waypoint> out = {{Phase::kAlign, low, opening, 0.8, Wait::kAssembled}};
  if (!keep_closed) {
    auto rel = PlanRelease(low, opening, p);
    out.insert(out.end(), rel.begin(), rel.end());
  }
  return out;
}

std::vector<Waypoint> PlanRelease(const Eigen::Isometry3d& now, double opening,
                                  const MotionParams& p) {
  return {
      {Phase::kRelease, now, opening + p.preshape_extra_m, 0.3, Wait::kReleased},
      {Phase::kDepart, Raised(now, p.clearance_m), opening + p.preshape_extra_m, 0.6},
  };
}

std::vector<Waypoint> PlanScrew(const Eigen::Isometry3d& inserted, const Eigen::Vector3d& axis_in,
                                double pitch_m, double thread_length_m, double opening,
                                const MotionParams& p) {
  std::vector<Waypoint> out;
  if (pitch_m <= 0 || thread_length_m <= 0) return out;
  const Eigen::Vector3d axis = axis_in.normalized();
  const double stroke = p.stroke_deg * M_PI / 180;
  const double total = 2 * M_PI * thread_length_m / pitch_m;
  const double open = opening + p.preshape_extra_m;
  // Each stroke starts turned back by half a stroke so the wrist swings
  // ±stroke/2 about its neutral pose.
  auto turned = [&](double angle, double advance) {
    Eigen::Isometry3d t = inserted;
    t.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix() * inserted.rotation();
    t.translation() -= advance * axis;
    return t;
  };
  double turned_in = 0;
  out.push_back({Phase::kTurnBack, turned(-stroke / 2, 0), opening, 0.3});
  while (turned_in < total - 1e-9) {
    const double step = std::min(stroke, total - turned_in);
    turned_in += step;
    const double a1 = turned_in * pitch_m / (2 * M_PI);
    const bool last = turned_in >= total - 1e-9;
    out.push_back({Phase::kTurn, turned(-stroke / 2 + step, a1), opening, 0.4,
                   last ? Wait::kScrewDone : Wait::kNone});
    if (last) break;
    out.push_back({Phase::kOpen, turned(-stroke / 2 + step, a1), open, 0.2});
    out.push_back({Phase::kTurnBack, turned(-stroke / 2, a1), open, 0.3});
    out.push_back({Phase::kClose, turned(-stroke / 2, a1), opening, 0.2});
  }
  return out;
}

std::vector<Waypoint> PlanDrive(const Eigen::Isometry3d& engaged, const Eigen::Vector3d& axis_point,
                                const Eigen::Vector3d& axis_in, double pitch_m,
                                double thread_length_m, double opening, const MotionParams& p) {
  std::vector<Waypoint> out;
  if (pitch_m <= 0 || thread_length_m <= 0 || p.drive_stroke_deg <= 0) return out;
  const Eigen::Vector3d axis = axis_in.normalized();
  const double stroke = p.drive_stroke_deg * M_PI / 180;
  const double total = 2 * M_PI * thread_length_m / pitch_m;
  // Clockwise seen from the head: positive about the direction of advance (-axis).
  auto turned = [&](double angle, double advance) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, -axis).toRotationMatrix();
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = R * engaged.rotation();
    t.translation() = axis_point + R * (engaged.translation() - axis_point) - advance * axis;
    return t;
  };
  double turned_in = 0;
  while (turned_in < total - 1e-9) {
    const double step = std::min(stroke, total - turned_in);
    turned_in += step;
    const double advance = turned_in * pitch_m / (2 * M_PI);
    const bool last = turned_in >= total - 1e-9;
    // A little extra on the last stroke so rounding cannot leave it short.
    out.push_back({Phase::kTurn, turned(last ? step * 1.1 : step, advance), opening,
                   0.3 * step / stroke + 0.05, last ? Wait::kScrewDone : Wait::kNone});
    if (last) break;
    out.push_back({Phase::kTurnBack, turned(0, advance), opening, 0.25 * step / stroke + 0.05});
  }
  return out;
}

Eigen::Isometry3d EngagedToolPose(const Eigen::Isometry3d& T_world_tool_now,
                                  const Eigen::Vector3d& tool_tip_m,
                                  const Eigen::Vector3d& drive_world,
                                  const Eigen::Vector3d& axis_in, double gap_m) {
  const Eigen::Vector3d axis = axis_in.normalized();
  const Eigen::Quaterniond align =
      Eigen::Quaterniond::FromTwoVectors(T_world_tool_now.rotation().col(1), axis);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = align.toRotationMatrix() * T_world_tool_now.rotation();
  // Place the tip: tip_world = out.translation() + R·tip = drive + gap·axis.
  out.translation() = drive_world + gap_m * axis - out.rotation() * tool_tip_m;
  return out;
}

}  // namespace democap::synthetic
