// A session's physical scene (capture framework §II-A..F): a Bullet world
// with a table, the assembly's parts as rigid bodies with point colliders,
// and the tracked hands as bones (capsules and a palm box). Each tick it applies
// the hands, steps the world, reads per-finger contacts, decides grasps with
// the 5-frame hysteresis, swaps collider levels, moves grasped bodies, checks
// the mate conditions, merges assembled parts, drives screws and computes
// the guidance.
//
// Colliders: every body carries the *fast* point colliders of its parts
// (200 spheres each), the only shapes that touch the table and other bodies.
// Finger contacts come from a query of our own on the sphere centres: of a
// part's *accurate* collider (1000 spheres) while it is free, of its fast
// one (with a hold tolerance) once grasped, the level the frame reports. So
// 1000-sphere shapes are never Bullet objects and never meet each other or
// the table (measured: six resting 1000-sphere compounds cost ~37 ms a step;
// 200-sphere ones ~0.7 ms), and the hand query runs once a tick, not in
// every substep.
//
// Hands are geometry, not Bullet bodies, and do not push parts: a body
// moves when it is grasped, following its hand through a velocity servo that
// keeps the hand-relative pose it had when grasped while the solver still
// resolves its contacts with the table and the other bodies.
//
// Assembly (§II-B, C): when a mate's three conditions hold while one of its
// parts is grasped and the order graph allows the join, B snaps to its CAD
// pose relative to A and both bodies become one (one compound, combined mass
// and inertia, momentum kept). A threaded mate (§II-F) instead inserts the
// bolt: it is then constrained to the hole axis and advances pitch·θ/360 as
// the hand, or a screwdriver whose tip engages its head, turns it; the target
// body is held fixed meanwhile and freed when the advance reaches the thread
// length, when the bolt is assembled. See docs/physics.md.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "server/assembly/order_state.h"
#include "server/assembly/screw_joint.h"
#include "server/core/scene_simulator.h"
#include "server/scene/assembly_model.h"
#include "server/scene/grasp_classifier.h"

class btBroadphaseInterface;
struct btBroadphasePair;
class btCollisionDispatcher;
class btCollisionShape;
class btDefaultCollisionConfiguration;
class btDiscreteDynamicsWorld;
class btRigidBody;
class btSequentialImpulseConstraintSolver;
struct btDispatcherInfo;

namespace democap::scene {

struct PhysicsOptions {
  int substeps = 2;                  // of 10 ms each per 20 ms tick
  double touch_distance_m = 0.001;   // a contact point this close counts as touching
  double gravity_m_s2 = 9.81;
  // A screwdriver engages a bolt head when its tip is this close to it and
  // its axis (class y) within engage_angle_deg of the hole axis.
  double engage_distance_m = 0.006;
  double engage_angle_deg = 20;
  core::SceneOverrides overrides;
};

class PhysicsScene final : public core::SceneSimulator {
 public:
  // `model` must outlive the scene (the session holds both).
  explicit PhysicsScene(const PhysicsAssemblyModel& model, PhysicsOptions options = {});
  ~PhysicsScene() override;
  PhysicsScene(const PhysicsScene&) = delete;
  PhysicsScene& operator=(const PhysicsScene&) = delete;

  void Step(const core::TickHands& hands, democap::v1::Frame* frame) override;

  // For tests and benchmarks.
  int part_count() const { return static_cast<int>(parts_.size()); }
  int PartIndex(const std::string& instance) const;  // -1 if unknown
  Eigen::Isometry3d PartPose(int part) const;         // class frame in the world
  democap::v1::GraspHolder Holder(int part) const;
  int BodyOf(int part) const;  // parts in one rigid body share the number
  const assembly::OrderState* order() const { return order_ ? &*order_ : nullptr; }
  // Screw advance of a threaded mate being driven, if any (metres).
  std::optional<double> ScrewAdvance(const std::string& mate) const;
  // The bare Bullet step of this world (what Step() spends in Bullet).
  void StepWorldOnly();

 private:
  struct Tag;
  struct Part;
  struct Body;
  struct HandBodies;
  struct Screw;

  // The dispatcher's near callback: narrow phase of one broadphase pair.
  static void NearCallback(btBroadphasePair& pair, btCollisionDispatcher& dispatcher, const btDispatcherInfo& info);
  void UpdateHand(int side, const democap::v1::Hand* hand);
  void RemoveHand(int side);
  void ServoGrasped(double fraction);
  void ReadContacts(std::vector<std::array<HandPartContacts, 2>>* contacts) const;
  void LevelContacts(int part, const geometry::PointCollider& level, double tolerance,
                     std::array<HandPartContacts, 2>* out) const;
  void UpdateGrasps(const std::vector<std::array<HandPartContacts, 2>>& part_contacts, democap::v1::Frame* frame);
  void CheckMates(democap::v1::Frame* frame);
  void DriveScrews(democap::v1::Frame* frame);
  void Guidance(democap::v1::Frame* frame);
  // Makes one body of `parts` at their current poses (mass, inertia and
  // momentum combined); returns its index. The old bodies are retired.
  int BuildBody(const std::vector<int>& parts, const std::vector<int>& old_bodies);
  void SetFixed(Body& body, bool fixed);
  Eigen::Isometry3d BodyPose(const Body& b) const;
  void SetPartPose(int part, const Eigen::Isometry3d& T_world_part);
  bool Grasped(const Body& b) const;
  double Threshold(double file_value, double override_value) const;

  const PhysicsAssemblyModel& model_;
  const PhysicsOptions options_;
  std::unique_ptr<btDefaultCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::vector<std::unique_ptr<btCollisionShape>> static_shapes_;
  std::vector<std::unique_ptr<btRigidBody>> static_bodies_;
  std::unique_ptr<Tag> table_tag_;
  std::vector<std::unique_ptr<Part>> parts_;
  std::vector<std::unique_ptr<Body>> bodies_;  // retired bodies stay, empty, so indices are stable
  std::array<std::unique_ptr<HandBodies>, 2> hands_;  // 0 left, 1 right
  std::array<Eigen::Isometry3d, 2> palm_{};           // this tick's palm pose per side
  std::array<Eigen::Isometry3d, 2> palm_prev_{};
  std::optional<assembly::OrderState> order_;
  std::vector<bool> mate_was_satisfied_;  // per spec mate: for REFUSED once per approach
  std::vector<std::unique_ptr<Screw>> screws_;
  std::vector<std::string> last_guidance_;  // per body: last arrow targets, for GUIDANCE events
  std::string last_tutorial_;
};

}  // namespace democap::scene
