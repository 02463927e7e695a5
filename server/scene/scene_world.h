// The Bullet world that advances a SceneState's bodies (the engine, not a
// second owner of truth): a table and a floor, and per live body a compound
// of its parts' fast point-collider spheres. Every call that changes the
// engine reads the touched bodies' poses, velocities and sleep state back
// into the SceneState, so the stages only ever read the state.
//
// Colliders: every body carries the *fast* point colliders of its parts
// (200 spheres each), the only shapes that touch the table and other bodies;
// 1000-sphere shapes are never Bullet objects (docs/physics.md).
//
// Not thread-safe; one per session, on its tick thread.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "server/scene/assembly_model.h"
#include "server/scene/physics_options.h"
#include "server/scene/scene_state.h"

class btBroadphaseInterface;
class btCollisionObject;
struct btBroadphasePair;
class btCollisionDispatcher;
class btCollisionShape;
class btDefaultCollisionConfiguration;
class btDiscreteDynamicsWorld;
class btRigidBody;
class btSequentialImpulseConstraintSolver;
struct btDispatcherInfo;

namespace democap::scene {

// Collision filter groups: parts meet the table, each other and robot
// links; a robot run's links (scene_robots) meet only parts.
inline constexpr int kPartCollisionGroup = 2;
inline constexpr int kRobotLinkCollisionGroup = 4;

class SceneWorld {
 public:
  // A world with the table and the floor and an engine body for every live
  // body of `state`, in index order (poses, velocities, fixed flags, gravity
  // and sleep state from the state). `model` must outlive the world.
  SceneWorld(const PhysicsAssemblyModel& model, const PhysicsOptions& options, SceneState* state);
  ~SceneWorld();
  SceneWorld(const SceneWorld&) = delete;
  SceneWorld& operator=(const SceneWorld&) = delete;

  // One Bullet step of h seconds; reads every live body back into `state`.
  void Step(double h_s, SceneState* state);

  // Engine body of state->bodies[body], built from its parts (T_body_part),
  // mass, inertia, pose and velocity, not yet in the world.
  void Create(int body, SceneState* state);
  // Adds a created body to the world (gravity off when driven or fixed).
  void Insert(int body, SceneState* state);
  // Takes a body out of the world and frees its engine objects.
  void Remove(int body);

  // Writes a body's pose (and its interpolation pose) or velocities.
  void SetPose(int body, const Eigen::Isometry3d& T_world_body, SceneState* state);
  void SetVelocity(int body, const Eigen::Vector3d& v_m_s, const Eigen::Vector3d& w_rad_s,
                   SceneState* state);
  // Gravity on or off for one body; wakes it (Bullet's activate(true)).
  void SetGravity(int body, bool on, SceneState* state);
  void Wake(int body, SceneState* state);
  // Kinematic with zero mass, or dynamic again with the state's mass and
  // inertia; the body leaves and re-enters the world (as SetFixed did).
  void SetKinematic(int body, bool kinematic, SceneState* state);

  // For the robot stage (scene_robots): the engine its kinematic link bodies
  // live in, and the state body an engine object is (-1: none of them).
  btDiscreteDynamicsWorld* engine() const { return world_.get(); }
  int BodyIndexOf(const btCollisionObject* object) const;

 private:
  struct Tag;
  struct Body;
  static void NearCallback(btBroadphasePair& pair, btCollisionDispatcher& dispatcher,
                           const btDispatcherInfo& info);
  void Read(int body, SceneState* state) const;
  void ApplyGravity(int body, const SceneState& state);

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
  std::vector<std::unique_ptr<Body>> bodies_;  // per state body; null when not live
};

// The scene's first state: each instance alone at its initial pose, in a
// body of its own (body i + n for part i; bodies 0..n-1 stay empty), the
// order graph at its start. Engine bodies are made by SceneWorld's constructor.
SceneState InitialState(const PhysicsAssemblyModel& model);

// Makes one body of `parts` at their current poses (mass, centre of mass and
// inertia combined by the parallel-axis theorem, in a new principal frame;
// linear and angular momentum of the old bodies kept), retires
// `old_bodies`, and gives the new body the hands that held them. Returns its
// index. With `world` null only the state is built (InitialState).
int BuildBody(const PhysicsAssemblyModel& model, const std::vector<int>& parts,
              const std::vector<int>& old_bodies, SceneState* state, SceneWorld* world);

// Holds a body still (a bolt's target while it is screwed) or frees it.
void SetFixed(int body, bool fixed, SceneState* state, SceneWorld* world);

// Moves the body of `part` so that the part is at T_world_part.
void SetPartPose(int part, const Eigen::Isometry3d& T_world_part, SceneState* state,
                 SceneWorld* world);

}  // namespace democap::scene
