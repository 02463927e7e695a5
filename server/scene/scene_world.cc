#include "server/scene/scene_world.h"

// Bullet's inline btVector3 code trips GCC's -Wmaybe-uninitialized once a
// Bullet shape is subclassed here (TableShape below); the code is Bullet's.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <BulletCollision/CollisionDispatch/btSimulationIslandManager.h>
#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <btBulletDynamicsCommon.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <map>

namespace democap::scene {
namespace {

// Collision filter groups: parts meet the table and each other. Hands are
// not Bullet objects: finger contacts come from scene_contacts, a query of
// our own on the point colliders' sphere centres.
enum Group : int { kTableGroup = 1, kPartGroup = kPartCollisionGroup };
constexpr int kPartMask = kTableGroup | kPartGroup | kRobotLinkCollisionGroup;
constexpr int kTableMask = kPartGroup;

// Speculative contact margin of the table. Bullet's compound algorithms give
// a child sphere a contact only once its AABB overlaps the other shape's,
// that is once it touches: a part placed exactly on the table got no contact
// in its first substep and sank 0.8 mm, and a falling part sank up to its
// speed x 10 ms (5 mm after a 20 cm drop) before being pushed out. With the
// table's AABB grown by this margin and absolute contact breaking thresholds
// (see the constructor), the spheres within it get speculative contacts,
// which the solver lets close only as far as the gap: no sinking for impacts
// up to kTableMarginM / substep = 2 m/s. Equal to gContactBreakingThreshold.
constexpr btScalar kTableMarginM = 0.02f;

// Sphere-box contacts by Bullet's analytic algorithm. btDefaultCollisionConfiguration
// leaves it unregistered (it is behind USE_BUGGY_SPHERE_BOX_ALGORITHM) and
// falls back to GJK, which made the spheres within kTableMarginM of the table
// the largest cost of a tick. Stateless: shared by every world.
btSphereBoxCollisionAlgorithm::CreateFunc* SphereBoxCreateFunc(bool swapped) {
  static btSphereBoxCollisionAlgorithm::CreateFunc sphere_box;
  static btSphereBoxCollisionAlgorithm::CreateFunc box_sphere = [] {
    btSphereBoxCollisionAlgorithm::CreateFunc f;
    f.m_swapped = true;
    return f;
  }();
  return swapped ? &box_sphere : &sphere_box;
}

// A speculative contact with gap g only acts if its point approaches the
// table faster than g per substep, so a body needs contacts only within the
// distance its points can cover in one: kSpeculativeSafety x (|v| + |w| r +
// g h) x h, r its reach from the centre of mass, plus kSpeculativeFloorM for
// what the solver adds within the substep (an edge landing makes the far
// edge of a bar move 1.5 x as fast as it fell; a hit from another part).
// Capped at kTableMarginM, the breaking threshold. A body at rest: 5 mm
// instead of 2 cm of speculative rows, the largest cost of a tick
// (docs/physics.md); a falling one keeps the full margin from 0.8 m/s on.
constexpr btScalar kSpeculativeFloorM = 0.004f;
constexpr btScalar kSpeculativeSafety = 2;

// Bullet puts bodies whose bounding boxes overlap into one simulation island
// (btSimulationIslandManager::findUnions walks the broadphase's pairs), and an
// island sleeps only when all of it may: the airplane's kit lies close enough
// that its parts' boxes chain into one island, so carrying one part kept all
// six awake (each ~0.14 ms a tick, docs/benchmarks.md) for as long as the hand
// moved it and 2 s after. Here two bodies share an island when a contact
// manifold between them has points (touching, or within the contact breaking
// threshold: what the solver couples), or when one of them is moving
// (ACTIVE_TAG: it moved within the last 2 s, or may not sleep) and their
// shapes' own boxes come within kWakeMarginM (the broadphase's boxes are grown
// by the 2 cm breaking threshold, which is what chained the kit), so that a
// moving part wakes what it is about to reach a few ticks before it gets there:
// a grasped cube pushed at 0.1 m/s into a sleeping one went 2.27 mm into it
// when only contacts woke it, under 2 mm with this (SceneMotion test).
constexpr btScalar kWakeMarginM = 0.005f;

class ContactIslands final : public btSimulationIslandManager {
 public:
  void updateActivationState(btCollisionWorld* world, btDispatcher* dispatcher) override {
    int tags = 0;
    btCollisionObjectArray& objects = world->getCollisionObjectArray();
    for (int i = 0; i < objects.size(); ++i) {
      btCollisionObject* o = objects[i];
      if (!o->isStaticOrKinematicObject()) o->setIslandTag(tags++);
      o->setCompanionId(-1);
      o->setHitFraction(1);
    }
    initUnionFind(tags);
    const auto merges = [](const btCollisionObject* o) {
      return o && o->mergesSimulationIslands();
    };
    for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
      const btPersistentManifold* m = dispatcher->getManifoldByIndexInternal(i);
      if (m->getNumContacts() > 0 && merges(m->getBody0()) && merges(m->getBody1()))
        getUnionFind().unite(m->getBody0()->getIslandTag(), m->getBody1()->getIslandTag());
    }
    const auto moving = [](const btCollisionObject* o) {
      return o->getActivationState() == ACTIVE_TAG ||
             o->getActivationState() == DISABLE_DEACTIVATION;
    };
    btOverlappingPairCache* pairs = world->getPairCache();
    for (int i = 0; i < pairs->getNumOverlappingPairs(); ++i) {
      const btBroadphasePair& p = pairs->getOverlappingPairArrayPtr()[i];
      const auto* a = static_cast<const btCollisionObject*>(p.m_pProxy0->m_clientObject);
      const auto* b = static_cast<const btCollisionObject*>(p.m_pProxy1->m_clientObject);
      if (!merges(a) || !merges(b) || !(moving(a) || moving(b))) continue;
      btVector3 a_min, a_max, b_min, b_max;
      a->getCollisionShape()->getAabb(a->getWorldTransform(), a_min, a_max);
      b->getCollisionShape()->getAabb(b->getWorldTransform(), b_min, b_max);
      const btVector3 grow(kWakeMarginM, kWakeMarginM, kWakeMarginM);
      if (TestAabbAgainstAabb2(a_min - grow, a_max + grow, b_min, b_max))
        getUnionFind().unite(a->getIslandTag(), b->getIslandTag());
    }
  }
};

// btDiscreteDynamicsWorld with ContactIslands in place of its own manager
// (which it owns and frees through the base's virtual destructor).
class ContactIslandWorld final : public btDiscreteDynamicsWorld {
 public:
  ContactIslandWorld(btDispatcher* dispatcher, btBroadphaseInterface* broadphase,
                     btConstraintSolver* solver, btCollisionConfiguration* config)
      : btDiscreteDynamicsWorld(dispatcher, broadphase, solver, config) {
    m_islandManager->~btSimulationIslandManager();
    btAlignedFree(m_islandManager);
    m_islandManager = new (btAlignedAlloc(sizeof(ContactIslands), 16)) ContactIslands();
  }
};

// The table's broadphase AABB is grown by kTableMarginM, so every body
// within it is paired with the table; SceneWorld::NearCallback narrows the
// margin to the body's reach (above) while that pair's narrow phase runs.
class TableShape final : public btBoxShape {
 public:
  explicit TableShape(const btVector3& half_extents_m) : btBoxShape(half_extents_m) {}
  void getAabb(const btTransform& t, btVector3& aabb_min, btVector3& aabb_max) const override {
    btBoxShape::getAabb(t, aabb_min, aabb_max);
    const btVector3 margin(margin_, margin_, margin_);
    aabb_min -= margin;
    aabb_max += margin;
  }
  void set_margin(btScalar m) { margin_ = m; }

 private:
  btScalar margin_ = kTableMarginM;
};

btTransform ToBt(const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.rotation());
  return btTransform(btQuaternion(q.x(), q.y(), q.z(), q.w()),
                     btVector3(t.translation().x(), t.translation().y(), t.translation().z()));
}

Eigen::Isometry3d FromBt(const btTransform& t) {
  const btQuaternion q = t.getRotation();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  out.translation() = Eigen::Vector3d(t.getOrigin().x(), t.getOrigin().y(), t.getOrigin().z());
  return out;
}

Eigen::Vector3d FromBt(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btVector3 ToBt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }

std::array<float, 12> EnginePose(const btTransform& t) {
  std::array<float, 12> out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = t.getBasis()[r][c];
  for (int i = 0; i < 3; ++i) out[9 + i] = t.getOrigin()[i];
  return out;
}

btTransform FromEnginePose(const std::array<float, 12>& p) {
  return btTransform(btMatrix3x3(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]),
                     btVector3(p[9], p[10], p[11]));
}

}  // namespace

struct SceneWorld::Tag {
  bool table = false;
  btScalar reach_m = 0;  // a body: how far its spheres reach from its centre of mass
};

struct SceneWorld::Body {
  std::vector<std::unique_ptr<btSphereShape>> spheres;  // one per radius
  std::unique_ptr<btCompoundShape> compound;            // every part's fast spheres
  std::unique_ptr<btRigidBody> rb;
  Tag tag;
};

SceneWorld::SceneWorld(const PhysicsAssemblyModel& model, const PhysicsOptions& options,
                       SceneState* state)
    : model_(model), options_(options) {
  config_ = std::make_unique<btDefaultCollisionConfiguration>();
  dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
  // Absolute contact breaking threshold (gContactBreakingThreshold, 2 cm), not
  // 2 % of each shape's size (0.7 mm for a 4 cm part): keeps the table's
  // speculative contacts (kTableMarginM).
  dispatcher_->setDispatcherFlags(
      dispatcher_->getDispatcherFlags() &
      ~btCollisionDispatcher::CD_USE_RELATIVE_CONTACT_BREAKING_THRESHOLD);
  dispatcher_->registerCollisionCreateFunc(SPHERE_SHAPE_PROXYTYPE, BOX_SHAPE_PROXYTYPE,
                                           SphereBoxCreateFunc(false));
  dispatcher_->registerCollisionCreateFunc(BOX_SHAPE_PROXYTYPE, SPHERE_SHAPE_PROXYTYPE,
                                           SphereBoxCreateFunc(true));
  dispatcher_->setNearCallback(&SceneWorld::NearCallback);
  broadphase_ = std::make_unique<btDbvtBroadphase>();
  solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
  world_ = std::make_unique<ContactIslandWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(),
                                                config_.get());
  world_->setGravity(btVector3(0, static_cast<btScalar>(-options_.gravity_m_s2), 0));

  // The table (the model's, by default 1.2 m x 0.8 m): top face at y = 0; a
  // floor (0.75 m) below catches what falls off. The floor is a box, not a btStaticPlaneShape: a
  // plane's infinite AABB made every sphere of every part a narrow-phase pair with it in every
  // substep (a third of the tick, docs/physics.md).
  const TableGeometry& table = model_.environment.table;
  table_tag_ = std::make_unique<Tag>();
  table_tag_->table = true;
  auto add_static = [&](std::unique_ptr<btCollisionShape> shape, const btVector3& origin) {
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape.get());
    info.m_friction = static_cast<btScalar>(table.friction);
    auto body = std::make_unique<btRigidBody>(info);
    body->setWorldTransform(btTransform(btQuaternion::getIdentity(), origin));
    body->setUserPointer(table_tag_.get());
    world_->addRigidBody(body.get(), kTableGroup, kTableMask);
    static_shapes_.push_back(std::move(shape));
    static_bodies_.push_back(std::move(body));
  };
  const auto m = [](double v) { return static_cast<btScalar>(v); };
  add_static(std::make_unique<TableShape>(
                 btVector3(m(table.width_m / 2), m(table.thickness_m / 2), m(table.depth_m / 2))),
             btVector3(0, m(-table.thickness_m / 2), 0));
  add_static(std::make_unique<btBoxShape>(btVector3(5, 0.05f, 5)),
             btVector3(0, m(-(table.floor_depth_m + 0.05)), 0));

  for (size_t i = 0; i < state->bodies.size(); ++i) {
    const int b = static_cast<int>(i);
    if (!state->bodies[i].alive()) continue;
    const BodyState saved = state->bodies[i];
    Create(b, state);
    Insert(b, state);
    if (saved.fixed) SetKinematic(b, true, state);
    btRigidBody& rb = *bodies_[i]->rb;
    rb.forceActivationState(saved.activation);
    rb.setDeactivationTime(saved.deactivation_time_s);
    Read(b, state);
  }
}

SceneWorld::~SceneWorld() {
  for (auto& b : bodies_)
    if (b) world_->removeRigidBody(b->rb.get());
  for (auto& b : static_bodies_) world_->removeRigidBody(b.get());
}

void SceneWorld::Read(int body, SceneState* state) const {
  DEMOCAP_CHECK(body < static_cast<int>(bodies_.size()) && bodies_[body]) << "body " << body;
  const btRigidBody& rb = *bodies_[body]->rb;
  BodyState& b = state->bodies[body];
  b.engine_pose = EnginePose(rb.getWorldTransform());
  b.T_world_body = FromBt(rb.getWorldTransform());
  b.v_m_s = FromBt(rb.getLinearVelocity());
  b.w_rad_s = FromBt(rb.getAngularVelocity());
  b.activation = rb.getActivationState();
  b.deactivation_time_s = rb.getDeactivationTime();
}

void SceneWorld::Step(double h_s, SceneState* state) {
  world_->stepSimulation(static_cast<btScalar>(h_s), 0);
  for (size_t i = 0; i < bodies_.size(); ++i)
    if (bodies_[i]) Read(static_cast<int>(i), state);
}

void SceneWorld::Create(int index, SceneState* state) {
  if (static_cast<int>(bodies_.size()) <= index) bodies_.resize(index + 1);
  const BodyState& s = state->bodies[index];
  auto body = std::make_unique<Body>();
  body->compound = std::make_unique<btCompoundShape>();
  std::map<double, btSphereShape*> sphere_of;
  for (int p : s.parts) {
    const PartState& part = state->parts[p];
    const geometry::PointCollider& fast = *model_.classes[model_.instances[p].part_class].fast;
    btSphereShape*& sphere = sphere_of[fast.radius_m];
    if (!sphere) {
      body->spheres.push_back(
          std::make_unique<btSphereShape>(static_cast<btScalar>(fast.radius_m)));
      sphere = body->spheres.back().get();
    }
    for (const auto& c : fast.centres_m)
      body->compound->addChildShape(
          btTransform(btQuaternion::getIdentity(), ToBt(Eigen::Vector3d(part.T_body_part * c))),
          sphere);
  }
  btRigidBody::btRigidBodyConstructionInfo info(static_cast<btScalar>(s.mass_kg), nullptr,
                                                body->compound.get(), ToBt(s.inertia_kg_m2));
  info.m_friction = 0.8f;
  info.m_rollingFriction = 0.001f;
  // Torsional friction of a flat contact patch (about 2/3 mu a for a patch
  // of radius a ~ 1.5 cm), which Bullet's point contacts lack: parts at rest
  // turned about the vertical (a 4 cm cube 0.9 deg in 10 s, an upright
  // cylinder 1.7 deg, creeping 2 mm).
  info.m_spinningFriction = 0.01f;
  info.m_linearDamping = 0.05f;
  info.m_angularDamping = 0.05f;
  body->rb = std::make_unique<btRigidBody>(info);
  body->rb->setWorldTransform(FromEnginePose(s.engine_pose));
  for (int k = 0; k < body->compound->getNumChildShapes(); ++k)
    body->tag.reach_m =
        std::max(body->tag.reach_m, body->compound->getChildTransform(k).getOrigin().length() +
                                        body->compound->getChildShape(k)->getMargin());
  body->rb->setUserPointer(&body->tag);
  body->rb->setLinearVelocity(ToBt(s.v_m_s));
  body->rb->setAngularVelocity(ToBt(s.w_rad_s));
  bodies_[index] = std::move(body);
  Read(index, state);
}

void SceneWorld::Insert(int body, SceneState* state) {
  world_->addRigidBody(bodies_[body]->rb.get(), kPartGroup, kPartMask);
  ApplyGravity(body, *state);
  Read(body, state);
}

void SceneWorld::Remove(int body) {
  if (body >= static_cast<int>(bodies_.size()) || !bodies_[body]) return;
  world_->removeRigidBody(bodies_[body]->rb.get());
  bodies_[body].reset();
}

// Gravity is off while a hand drives the body (the servo sets its velocity)
// and while it is fixed.
void SceneWorld::ApplyGravity(int body, const SceneState& state) {
  const BodyState& b = state.bodies[body];
  if (b.fixed || b.driver >= 0) bodies_[body]->rb->setGravity(btVector3(0, 0, 0));
}

void SceneWorld::SetPose(int body, const Eigen::Isometry3d& T_world_body, SceneState* state) {
  btRigidBody& rb = *bodies_[body]->rb;
  rb.setWorldTransform(ToBt(T_world_body));
  rb.setInterpolationWorldTransform(rb.getWorldTransform());
  Read(body, state);
}

void SceneWorld::SetVelocity(int body, const Eigen::Vector3d& v_m_s, const Eigen::Vector3d& w_rad_s,
                             SceneState* state) {
  btRigidBody& rb = *bodies_[body]->rb;
  rb.setLinearVelocity(ToBt(v_m_s));
  rb.setAngularVelocity(ToBt(w_rad_s));
  rb.activate(true);
  Read(body, state);
}

void SceneWorld::SetGravity(int body, bool on, SceneState* state) {
  btRigidBody& rb = *bodies_[body]->rb;
  rb.setGravity(on ? world_->getGravity() : btVector3(0, 0, 0));
  rb.activate(true);
  Read(body, state);
}

void SceneWorld::Wake(int body, SceneState* state) {
  bodies_[body]->rb->activate(true);
  Read(body, state);
}

void SceneWorld::SetKinematic(int body, bool kinematic, SceneState* state) {
  btRigidBody& rb = *bodies_[body]->rb;
  const BodyState& b = state->bodies[body];
  world_->removeRigidBody(&rb);
  if (kinematic) {
    rb.setMassProps(0, btVector3(0, 0, 0));
    rb.setCollisionFlags(rb.getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    rb.setLinearVelocity(btVector3(0, 0, 0));
    rb.setAngularVelocity(btVector3(0, 0, 0));
    rb.setActivationState(DISABLE_DEACTIVATION);
  } else {
    rb.setCollisionFlags(rb.getCollisionFlags() & ~btCollisionObject::CF_KINEMATIC_OBJECT);
    rb.setMassProps(static_cast<btScalar>(b.mass_kg), ToBt(b.inertia_kg_m2));
    rb.updateInertiaTensor();
    rb.forceActivationState(ACTIVE_TAG);
  }
  world_->addRigidBody(&rb, kPartGroup, kPartMask);
  if (kinematic || b.driver >= 0) rb.setGravity(btVector3(0, 0, 0));
  Read(body, state);
}

int SceneWorld::BodyIndexOf(const btCollisionObject* object) const {
  for (size_t i = 0; i < bodies_.size(); ++i)
    if (bodies_[i] && bodies_[i]->rb.get() == object) return static_cast<int>(i);
  return -1;
}

void SceneWorld::NearCallback(btBroadphasePair& pair, btCollisionDispatcher& dispatcher,
                              const btDispatcherInfo& info) {
  const btCollisionObject* table = nullptr;
  const btRigidBody* body = nullptr;
  btScalar reach = 0;
  for (const btBroadphaseProxy* proxy : {pair.m_pProxy0, pair.m_pProxy1}) {
    const auto* object = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    const auto* tag = static_cast<const Tag*>(object->getUserPointer());
    if (!tag) continue;
    if (tag->table && dynamic_cast<const TableShape*>(object->getCollisionShape())) table = object;
    if (!tag->table) {
      body = btRigidBody::upcast(object);
      reach = tag->reach_m;
    }
  }
  if (!table || !body) {
    btCollisionDispatcher::defaultNearCallback(pair, dispatcher, info);
    return;
  }
  // Speculative contacts with the table as far as this body can move in the
  // substep (kSpeculativeSafety); the shape is the table's own, restored
  // before the next pair (and the next broadphase update) sees it.
  const btScalar h = info.m_timeStep;
  const btScalar speed = body->getLinearVelocity().length() +
                         body->getAngularVelocity().length() * reach +
                         body->getGravity().length() * h;
  auto* shape = const_cast<TableShape*>(static_cast<const TableShape*>(table->getCollisionShape()));
  shape->set_margin(std::min(kTableMarginM, kSpeculativeFloorM + kSpeculativeSafety * speed * h));
  btCollisionDispatcher::defaultNearCallback(pair, dispatcher, info);
  shape->set_margin(kTableMarginM);
}

SceneState InitialState(const PhysicsAssemblyModel& model) {
  SceneState s;
  const size_t n = model.instances.size();
  s.parts.resize(n);
  s.bodies.resize(n);
  for (size_t i = 0; i < n; ++i) {
    s.parts[i].body = static_cast<int>(i);
    s.parts[i].T_body_part = model.instances[i].T_world_initial;  // body i is the identity
  }
  for (size_t i = 0; i < n; ++i) BuildBody(model, {static_cast<int>(i)}, {}, &s, nullptr);
  if (model.graph) s.order = assembly::OrderState::Start(*model.graph);
  s.mate_was_satisfied.assign(model.mates.size(), false);
  return s;
}

int BuildBody(const PhysicsAssemblyModel& model, const std::vector<int>& parts,
              const std::vector<int>& old_bodies, SceneState* state, SceneWorld* world) {
  std::vector<Eigen::Isometry3d> T_world_part;
  for (int p : parts) T_world_part.push_back(PartPose(*state, p));
  const auto mass_of = [&](int p) -> const geometry::MassProperties& {
    return model.classes[model.instances[p].part_class].mass;
  };
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < parts.size(); ++k) {
    const auto& mp = mass_of(parts[k]);
    mass += mp.mass_kg;
    com += mp.mass_kg * (T_world_part[k] * mp.com_m);
  }
  DEMOCAP_CHECK(mass > 0) << "a body of " << parts.size() << " parts has mass " << mass;
  com /= mass;
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < parts.size(); ++k) {
    const auto& mp = mass_of(parts[k]);
    const Eigen::Matrix3d R = T_world_part[k].rotation();
    const Eigen::Vector3d d = T_world_part[k] * mp.com_m - com;
    inertia += R * mp.inertia_com_kg_m2 * R.transpose() +
               mp.mass_kg * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  const geometry::PrincipalInertia principal = geometry::PrincipalAxes(inertia);
  Eigen::Isometry3d T_world_body = Eigen::Isometry3d::Identity();
  T_world_body.linear() = principal.R_mesh_principal;
  T_world_body.translation() = com;

  // Momentum of what is being merged, about the new centre of mass.
  Eigen::Vector3d p_lin = Eigen::Vector3d::Zero(), l_ang = Eigen::Vector3d::Zero();
  for (int ob : old_bodies) {
    const BodyState& b = state->bodies[ob];
    if (!b.alive() || b.fixed || b.constrained) continue;
    const Eigen::Isometry3d& T = b.T_world_body;
    const Eigen::Matrix3d I =
        T.rotation() * b.inertia_kg_m2.asDiagonal() * T.rotation().transpose();
    p_lin += b.mass_kg * b.v_m_s;
    l_ang += I * b.w_rad_s + b.mass_kg * (T.translation() - com).cross(b.v_m_s);
  }

  const int index = static_cast<int>(state->bodies.size());
  BodyState body;
  body.parts = parts;
  body.mass_kg = mass;
  body.inertia_kg_m2 = principal.moments_kg_m2;
  body.T_world_body = T_world_body;
  body.engine_pose = EnginePose(ToBt(T_world_body));
  for (size_t k = 0; k < parts.size(); ++k) {
    PartState& part = state->parts[parts[k]];
    part.T_body_part = T_world_body.inverse() * T_world_part[k];
    part.body = index;
  }
  if (!old_bodies.empty()) {
    const Eigen::Matrix3d I = principal.R_mesh_principal * body.inertia_kg_m2.asDiagonal() *
                              principal.R_mesh_principal.transpose();
    body.v_m_s = FromBt(ToBt(Eigen::Vector3d(p_lin / mass)));
    body.w_rad_s = FromBt(ToBt(Eigen::Vector3d(I.inverse() * l_ang)));
  }
  state->bodies.push_back(std::move(body));
  if (world) world->Create(index, state);
  // A hand that held either body holds the merged one.
  BodyState& merged = state->bodies[index];
  for (int ob : old_bodies) {
    BodyState& b = state->bodies[ob];
    for (int side = 0; side < 2; ++side)
      if (b.grasp[side].grasped() && !merged.grasp[side].grasped())
        merged.grasp[side] = b.grasp[side];
    if (world) world->Remove(ob);
    b.parts.clear();
    b.driver = -1;
  }
  for (int side = 0; side < 2 && merged.driver < 0; ++side)
    if (merged.grasp[side].grasped() && state->hands[side]) merged.driver = side;
  if (merged.driver >= 0) {
    merged.T_palm_body = state->hands[merged.driver]->T_world_palm.inverse() * T_world_body;
    merged.target = merged.target_prev = T_world_body;
  }
  if (world) world->Insert(index, state);
  return index;
}

void SetFixed(int body, bool fixed, SceneState* state, SceneWorld* world) {
  BodyState& b = state->bodies[body];
  if (b.fixed == fixed || !b.alive()) return;
  b.fixed = fixed;
  world->SetKinematic(body, fixed, state);
}

void SetPartPose(int part, const Eigen::Isometry3d& T_world_part, SceneState* state,
                 SceneWorld* world) {
  const PartState& p = state->parts[part];
  world->SetPose(p.body, Eigen::Isometry3d(T_world_part * p.T_body_part.inverse()), state);
}

}  // namespace democap::scene
