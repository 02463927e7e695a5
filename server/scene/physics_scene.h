// A session's physical scene (capture framework §II-A, §II-E): a Bullet world
// with a table, the assembly's parts as rigid bodies with point colliders,
// and the tracked hands as kinematic contact-only bones. Each tick it applies
// the hands, steps the world, reads per-finger contacts, decides grasps with
// the 5-frame hysteresis, swaps collider levels and moves grasped parts.
//
// Colliders: every part's dynamic body carries the *fast* point collider
// (200 spheres), the only shape that touches the table and other parts. A
// second, kinematic and contact-only object carries the *accurate* collider
// (1000 spheres), follows the body and collides with hand bones only: it
// gives finger contacts while the part is free. Once grasped, finger contacts
// come from the fast collider, the level the frame reports. So 1000-sphere
// shapes never meet each other or the table (measured: six resting
// 1000-sphere compounds cost ~37 ms a step; 200-sphere ones ~0.7 ms).
//
// Hands are kinematic and do not push parts (no contact response): a part
// moves when it is grasped, following its hand through a velocity servo that
// keeps the hand-relative pose it had when grasped while the solver still
// resolves its contacts with the table and the other parts. See docs/physics.md.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "server/core/scene.h"
#include "server/scene/assembly_model.h"
#include "server/scene/grasp_classifier.h"

class btBroadphaseInterface;
class btCollisionDispatcher;
class btCollisionShape;
class btDefaultCollisionConfiguration;
class btDiscreteDynamicsWorld;
class btRigidBody;
class btSequentialImpulseConstraintSolver;

namespace democap::scene {

struct PhysicsOptions {
  int substeps = 2;                  // of 10 ms each per 20 ms tick
  double touch_distance_m = 0.001;   // a contact point this close counts as touching
  double gravity_m_s2 = 9.81;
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
  Eigen::Isometry3d PartPose(int part) const;  // class frame in the world
  democap::v1::GraspHolder Holder(int part) const;
  // The bare Bullet step of this world (what Step() spends in Bullet).
  void StepWorldOnly();

 private:
  struct Tag;
  struct Part;
  struct HandBodies;

  void UpdateHand(int side, const democap::v1::Hand* hand);
  void RemoveHand(int side);
  void ServoGrasped(double fraction);
  void ReadContacts(std::vector<std::array<HandPartContacts, 2>>* contacts);
  void FastContacts(int part, std::array<HandPartContacts, 2>* out) const;
  Eigen::Isometry3d BodyPose(const Part& p) const;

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
  std::array<std::unique_ptr<HandBodies>, 2> hands_;  // 0 left, 1 right
  std::array<Eigen::Isometry3d, 2> palm_{};           // this tick's palm pose per side
};

}  // namespace democap::scene
