// Test helpers for the physical scene: models from inline specs, a driver
// that ticks a PhysicsScene the way a session does (frame tick and time set,
// frame.hands filled with the applied hands, left first), event and contact
// look-ups, and geometric measures (angles, box penetration depth).
#pragma once

#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "server/core/transforms.h"
#include "server/scene/assembly_loader.h"
#include "server/scene/physics_scene.h"

namespace democap::testing {

using democap::v1::Frame;
using democap::v1::Hand;

// One collider cache per test binary: each mesh's colliders are built once.
inline std::shared_ptr<geometry::PointColliderCache> SharedColliderCache() {
  static const auto cache = std::make_shared<geometry::PointColliderCache>();
  return cache;
}

// An assembly from a spec in protobuf text format (primitive meshes only).
// Records a test failure and returns nullptr when it does not build.
inline std::shared_ptr<scene::PhysicsAssemblyModel> ModelFromText(const std::string& textproto) {
  democap::v1::AssemblySpec spec;
  if (!google::protobuf::TextFormat::ParseFromString(textproto, &spec)) {
    ADD_FAILURE() << "spec does not parse:\n" << textproto;
    return nullptr;
  }
  auto model = scene::BuildAssemblyModel(spec, ".", "test", SharedColliderCache());
  if (!model.ok()) {
    ADD_FAILURE() << model.status().ToString();
    return nullptr;
  }
  return *model;
}

// Ticks one PhysicsScene with explicit hands, as Session does.
class SceneDriver {
 public:
  explicit SceneDriver(const scene::PhysicsAssemblyModel& model, scene::PhysicsOptions options = {})
      : scene_(model, options) {}

  Frame Step(const std::optional<Hand>& left, const std::optional<Hand>& right) {
    Frame f;
    f.set_tick(tick_);
    f.set_time_us(tick_ * 20'000);
    ++tick_;
    core::TickHands hands;
    hands.left = left;
    hands.right = right;
    if (left) *f.add_hands()->mutable_hand() = *left;
    if (right) *f.add_hands()->mutable_hand() = *right;
    scene_.Step(hands, &f);
    return f;
  }
  Frame StepRight(const std::optional<Hand>& right) { return Step(std::nullopt, right); }

  scene::PhysicsScene& scene() { return scene_; }
  int64_t next_tick() const { return tick_; }

 private:
  scene::PhysicsScene scene_;
  int64_t tick_ = 0;
};

inline std::vector<democap::v1::Event> EventsOf(const Frame& f, democap::v1::EventKind kind) {
  std::vector<democap::v1::Event> out;
  for (const auto& e : f.events())
    if (e.kind() == kind) out.push_back(e);
  return out;
}

// True when the frame reports `finger` of the hand on `side` touching `part`.
inline bool Touches(const Frame& f, democap::v1::HandSide side, democap::v1::Finger finger,
                    const std::string& part) {
  for (const auto& hs : f.hands()) {
    if (hs.hand().side() != side) continue;
    for (const auto& c : hs.contacts())
      if (c.finger() == finger &&
          std::find(c.parts().begin(), c.parts().end(), part) != c.parts().end())
        return true;
  }
  return false;
}

inline int ContactCount(const Frame& f) {
  int n = 0;
  for (const auto& hs : f.hands()) n += hs.contacts_size();
  return n;
}

inline Eigen::Isometry3d PalmPose(const Hand& h) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = core::ToEigen(h.palm_orientation()).normalized().toRotationMatrix();
  t.translation() = core::ToEigen(h.palm_position_m());
  return t;
}

inline double AngleRad(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle();
}
inline double Deg(double rad) { return rad * 180.0 / M_PI; }
inline double Rad(double deg) { return deg * M_PI / 180.0; }

// Penetration depth of two solid boxes (pose of the centre, half extents):
// the smallest overlap over the 15 separating-axis candidates, 0 when some
// axis separates them. Exact for the depth along the best face or edge axis.
inline double BoxPenetration(const Eigen::Isometry3d& A, const Eigen::Vector3d& ha,
                             const Eigen::Isometry3d& B, const Eigen::Vector3d& hb) {
  const Eigen::Matrix3d ra = A.rotation(), rb = B.rotation();
  const Eigen::Vector3d d = B.translation() - A.translation();
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < 3; ++i) axes.push_back(ra.col(i));
  for (int i = 0; i < 3; ++i) axes.push_back(rb.col(i));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d c = ra.col(i).cross(rb.col(j));
      if (c.norm() > 1e-6) axes.push_back(c.normalized());
    }
  double depth = std::numeric_limits<double>::infinity();
  for (const auto& n : axes) {
    double pa = 0, pb = 0;
    for (int i = 0; i < 3; ++i) {
      pa += ha[i] * std::abs(ra.col(i).dot(n));
      pb += hb[i] * std::abs(rb.col(i).dot(n));
    }
    depth = std::min(depth, pa + pb - std::abs(d.dot(n)));
  }
  return std::max(0.0, depth);
}

inline bool Finite(const Eigen::Isometry3d& t) { return t.matrix().allFinite(); }

}  // namespace democap::testing
