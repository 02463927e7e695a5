// A scripted demonstration of a whole assembly, open loop: for each mate in
// a valid order, a right-hand pinch lifts part B from where it rests,
// carries it over its mate pose on A (A's pose chained from the spec), sets
// it down 4 mm above it, lets go and withdraws; a threaded mate's bolt is
// then turned by the hand about its axis, 10° a tick, following its advance,
// until it is home. Simple poses written in the test, one hand frame per tick.
#pragma once

#include <cmath>
#include <map>
#include <vector>

#include "scripted_hand.h"
#include "server/scene/assembly_model.h"

namespace democap::testing {

inline std::vector<democap::v1::Hand> ScriptAssembly(const scene::PhysicsAssemblyModel& model,
                                                     const std::vector<std::string>& mate_order) {
  std::vector<democap::v1::Hand> out;
  std::vector<Eigen::Isometry3d> pose;
  for (const auto& inst : model.instances) pose.push_back(inst.T_world_initial);
  auto at = [](const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = R;
    t.translation() = p;
    return t;
  };
  auto pinch = [&](const Eigen::Isometry3d& grip, double gap) {
    out.push_back(ScriptedPinchAt(democap::v1::HAND_SIDE_RIGHT, grip, gap));
  };
  auto move = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, int n, double gap) {
    for (int i = 1; i <= n; ++i) {
      const double f = static_cast<double>(i) / n;
      pinch(at(a.translation() + f * (b.translation() - a.translation()),
               Eigen::Quaterniond(a.rotation())
                   .slerp(f, Eigen::Quaterniond(b.rotation()))
                   .toRotationMatrix()),
            gap);
    }
  };
  for (const auto& name : mate_order) {
    const scene::MateModel* m = nullptr;
    for (const auto& mm : model.mates)
      if (mm.spec.name() == name) m = &mm;
    if (!m) continue;
    const auto& cls = model.classes[model.instances[m->part_b].part_class];
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (const auto& v : cls.mesh.vertices_m) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    const Eigen::Vector3d ext = hi - lo;
    // Pinch across the narrower horizontal extent.
    const bool across_z = ext.z() < ext.x();
    const Eigen::Matrix3d R =
        across_z ? Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix()
                 : Eigen::Matrix3d::Identity();
    const double gap = (across_z && !m->threaded ? ext.z() : ext.x()) - 0.001;
    // Low on the part, where tapered parts are widest; a bolt by its head.
    Eigen::Vector3d grip_local = (lo + hi) / 2;
    grip_local.y() = m->threaded ? hi.y() - 0.002 : lo.y() + std::min(ext.y() / 2, 0.004);
    const Eigen::Isometry3d start = pose[m->part_b];
    Eigen::Isometry3d goal = pose[m->part_a] * m->T_a_b;
    if (m->threaded) goal = goal * Eigen::Translation3d(0, m->thread_length_m, 0);
    // The pinch axis is the part's own; the hand turns the part from its
    // resting orientation to its mated one on the way.
    // The hand starts upright (palm above), pinching across the part's axis
    // as seen from above; it ends turned as the part turns.
    Eigen::Vector3d axis = start.rotation() * (R * Eigen::Vector3d::UnitX());
    // A bolt lying on its side: across its axis, horizontally, by the head.
    const bool lying = m->threaded && std::abs(start.rotation()(1, 1)) < 0.7;
    if (lying) axis = Eigen::Vector3d::UnitY().cross(start.rotation().col(1));
    axis.y() = 0;
    const Eigen::Matrix3d R0 =
        Eigen::AngleAxisd(std::atan2(-axis.z(), axis.x()), Eigen::Vector3d::UnitY())
            .toRotationMatrix();
    const Eigen::Matrix3d R1 = goal.rotation() * start.rotation().transpose() * R0;
    const Eigen::Isometry3d g0 = at(start * grip_local, R0);
    // Set down 4 mm above the mate pose; a bolt exactly at its entry pose, so
    // the fingers stay on its head when it is inserted.
    const Eigen::Isometry3d g1 =
        at(goal * grip_local + Eigen::Vector3d(0, m->threaded ? 0 : 0.004, 0), R1);
    const Eigen::Isometry3d up0 = at(g0.translation() + Eigen::Vector3d(0, 0.07, 0), R0);
    const Eigen::Isometry3d up1 = at(g1.translation() + Eigen::Vector3d(0, 0.07, 0), R1);
    for (int i = 0; i < 4; ++i) pinch(g0, gap + 0.03);
    for (int i = 0; i < 7; ++i) pinch(g0, gap);
    move(g0, up0, 15, gap);
    move(up0, up1, 30, gap);
    move(up1, g1, 15, gap);
    for (int i = 0; i < 6; ++i) pinch(g1, gap);
    if (m->threaded) {
      const Eigen::Vector3d axis_point = goal * grip_local;
      for (int i = 1; i <= 3; ++i)
        pinch(at(g1.translation() + (axis_point - g1.translation()) * i / 3.0, R1), gap);
      const double total_deg = 360.0 * m->thread_length_m / m->pitch_m;
      for (double deg = 10; deg <= total_deg + 40; deg += 10) {
        const double advance = std::min(m->thread_length_m, m->pitch_m * deg / 360.0);
        pinch(at(axis_point - Eigen::Vector3d(0, advance, 0),
                 Eigen::AngleAxisd(-deg * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                     R1),
              gap);
      }
      pose[m->part_b] = pose[m->part_a] * m->T_a_b;
      for (int i = 0; i < 6; ++i) out.push_back(out.back());
      democap::v1::Hand open = out.back();
      for (int i = 0; i < 8; ++i) out.push_back(open);
    } else {
      pose[m->part_b] = pose[m->part_a] * m->T_a_b;
    }
    for (int i = 0; i < 8; ++i) pinch(g1, gap + 0.03);
    move(g1, at(g1.translation() + Eigen::Vector3d(0, 0.08, 0), R1), 10, gap + 0.03);
  }
  return out;
}

}  // namespace democap::testing
