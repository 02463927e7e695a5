#include "server/scene/physics_scene.h"

// Bullet's inline btVector3 code trips GCC's -Wmaybe-uninitialized once a
// Bullet shape is subclassed here (TableShape below); the code is Bullet's.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <BulletCollision/CollisionDispatch/btSphereBoxCollisionAlgorithm.h>
#include <btBulletDynamicsCommon.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>
#include <map>

#include "server/assembly/guidance.h"
#include "server/assembly/mate_condition.h"
#include "server/common/clock.h"
#include "server/core/transforms.h"

namespace democap::scene {
namespace {

// Collision filter groups: parts meet the table and each other. Hands are
// not Bullet objects: finger contacts come from ReadContacts(), a query of
// our own on the point colliders' sphere centres.
enum Group : int { kTableGroup = 1, kPartGroup = 2 };
constexpr int kPartMask = kTableGroup | kPartGroup;
constexpr int kTableMask = kPartGroup;
constexpr int kPalm = 5;
constexpr int kBonesPerHand = 21;  // 5 digits x 4 bones + palm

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

// How much faster than its goal the servo may move a grasped body to catch
// up with it: 1 mm and 1.1 degrees per 10 ms substep (ServoGrasped).
constexpr double kServoCatchUpM_S = 0.1;
constexpr double kServoCatchUpRad_S = 2.0;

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

// The table's broadphase AABB is grown by kTableMarginM, so every body
// within it is paired with the table; PhysicsScene::NearCallback narrows the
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

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double f) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = a.translation() + f * (b.translation() - a.translation());
  out.linear() = Eigen::Quaterniond(a.rotation()).slerp(f, Eigen::Quaterniond(b.rotation())).toRotationMatrix();
  return out;
}

const char* SideName(int side) { return side == 0 ? "left" : "right"; }
democap::v1::HandSide ProtoSide(int side) {
  return side == 0 ? democap::v1::HAND_SIDE_LEFT : democap::v1::HAND_SIDE_RIGHT;
}

democap::v1::Event* AddEvent(democap::v1::Frame* frame, democap::v1::EventKind kind, const std::string& part,
                             const std::string& detail) {
  auto* e = frame->add_events();
  e->set_tick(frame->tick());
  e->set_kind(kind);
  e->set_part(part);
  e->set_detail(detail);
  return e;
}

}  // namespace

struct PhysicsScene::Tag {
  enum Kind { kTable, kBody, kHandBone } kind = kTable;
  int index = -1;   // body or part
  int side = -1;
  int finger = -1;  // 0..4 digits, 5 palm
  // A body: how far its spheres reach from its centre of mass (m).
  btScalar reach_m = 0;
};

struct PhysicsScene::Part {
  const PartClassModel* cls = nullptr;
  std::string name;
  int body = -1;
  Eigen::Isometry3d T_body_part = Eigen::Isometry3d::Identity();
  double hold_tolerance = 0;
};

struct PhysicsScene::Body {
  std::vector<int> parts;  // the first is the root, whose name the frame reports
  std::vector<std::unique_ptr<btSphereShape>> spheres;  // one per radius
  std::unique_ptr<btCompoundShape> compound;            // every part's fast spheres
  std::unique_ptr<btRigidBody> rb;
  Tag tag;
  double mass = 0;
  Eigen::Vector3d inertia = Eigen::Vector3d::Zero();
  std::array<GraspHysteresis, 2> grasp;
  int driver = -1;  // side whose palm the body follows, -1 free
  Eigen::Isometry3d T_palm_body = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d target_prev = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
  bool fixed = false;        // held still while a bolt is screwed into it
  bool constrained = false;  // a bolt on its hole axis: posed by its screw
};

struct PhysicsScene::HandBodies {
  std::array<bool, kBonesPerHand> present{};  // tracked this tick
  std::array<Tag, kBonesPerHand> tags;
  std::array<double, kBonesPerHand> length{}, radius{};
  std::array<Eigen::Vector3d, kBonesPerHand> prev{}, next{};  // bone joints, world
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  Eigen::Vector3d palm_half = Eigen::Vector3d::Zero();
};

struct PhysicsScene::Screw {
  int mate = 0;
  assembly::ScrewJoint joint;
  double reported_deg = 0;  // rotation at the last SCREW_PROGRESS event
  std::optional<Eigen::Quaterniond> driver_prev;  // orientation of what turns it, last tick
};

PhysicsScene::PhysicsScene(const PhysicsAssemblyModel& model, PhysicsOptions options)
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
  dispatcher_->setNearCallback(&PhysicsScene::NearCallback);
  broadphase_ = std::make_unique<btDbvtBroadphase>();
  solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
  world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(),
                                                     config_.get());
  world_->setGravity(btVector3(0, static_cast<btScalar>(-options_.gravity_m_s2), 0));

  // The table: top face at y = 0, 1.2 m x 0.8 m; a floor 0.75 m below catches
  // what falls off. The floor is a box, not a btStaticPlaneShape: a plane's
  // infinite AABB made every sphere of every part a narrow-phase pair with it
  // in every substep (a third of the tick, docs/physics.md).
  table_tag_ = std::make_unique<Tag>();
  auto add_static = [&](std::unique_ptr<btCollisionShape> shape, const btVector3& origin) {
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape.get());
    info.m_friction = 0.8f;
    auto body = std::make_unique<btRigidBody>(info);
    body->setWorldTransform(btTransform(btQuaternion::getIdentity(), origin));
    body->setUserPointer(table_tag_.get());
    world_->addRigidBody(body.get(), kTableGroup, kTableMask);
    static_shapes_.push_back(std::move(shape));
    static_bodies_.push_back(std::move(body));
  };
  add_static(std::make_unique<TableShape>(btVector3(0.6f, 0.025f, 0.4f)), btVector3(0, -0.025f, 0));
  add_static(std::make_unique<btBoxShape>(btVector3(5, 0.05f, 5)), btVector3(0, -0.8f, 0));

  std::vector<Eigen::Isometry3d> initial;
  for (size_t i = 0; i < model_.instances.size(); ++i) {
    const auto& inst = model_.instances[i];
    auto p = std::make_unique<Part>();
    p->cls = &model_.classes[inst.part_class];
    p->name = inst.name;
    p->hold_tolerance = p->cls->fast->poisson_radius_m;
    parts_.push_back(std::move(p));
    initial.push_back(inst.T_world_initial);
  }
  // A part's pose before it has a body: BuildBody reads poses through T_body_part.
  for (size_t i = 0; i < parts_.size(); ++i) {
    bodies_.push_back(std::make_unique<Body>());
    parts_[i]->body = static_cast<int>(i);
    bodies_[i]->rb = nullptr;
  }
  for (size_t i = 0; i < parts_.size(); ++i) {
    parts_[i]->T_body_part = initial[i];  // with no rigid body yet, BodyPose is the identity
    BuildBody({static_cast<int>(i)}, {});
  }
  if (model_.graph) order_ = assembly::OrderState::Start(*model_.graph);
  mate_was_satisfied_.assign(model_.mates.size(), false);
}

PhysicsScene::~PhysicsScene() {
  RemoveHand(0);
  RemoveHand(1);
  for (auto& b : bodies_)
    if (b->rb) world_->removeRigidBody(b->rb.get());
  for (auto& b : static_bodies_) world_->removeRigidBody(b.get());
}

Eigen::Isometry3d PhysicsScene::BodyPose(const Body& b) const {
  return b.rb ? FromBt(b.rb->getWorldTransform()) : Eigen::Isometry3d::Identity();
}

Eigen::Isometry3d PhysicsScene::PartPose(int part) const {
  const Part& p = *parts_[part];
  return BodyPose(*bodies_[p.body]) * p.T_body_part;
}

int PhysicsScene::PartIndex(const std::string& instance) const {
  for (size_t i = 0; i < parts_.size(); ++i)
    if (parts_[i]->name == instance) return static_cast<int>(i);
  return -1;
}

int PhysicsScene::BodyOf(int part) const { return parts_[part]->body; }

bool PhysicsScene::Grasped(const Body& b) const { return b.grasp[0].grasped() || b.grasp[1].grasped(); }

democap::v1::GraspHolder PhysicsScene::Holder(int part) const {
  const Body& b = *bodies_[parts_[part]->body];
  const bool l = b.grasp[0].grasped(), r = b.grasp[1].grasped();
  return l && r ? democap::v1::GRASP_HOLDER_BOTH
         : l    ? democap::v1::GRASP_HOLDER_LEFT
         : r    ? democap::v1::GRASP_HOLDER_RIGHT
                : democap::v1::GRASP_HOLDER_NONE;
}

std::optional<double> PhysicsScene::ScrewAdvance(const std::string& mate) const {
  for (const auto& s : screws_)
    if (model_.mates[s->mate].spec.name() == mate) return s->joint.advance_m();
  return std::nullopt;
}

double PhysicsScene::Threshold(double file_value, double override_value) const {
  return override_value > 0 ? override_value : file_value;
}

// Mass, centre of mass and inertia of the union of `parts` at their current
// poses (parallel-axis theorem), in a new principal body frame; linear and
// angular momentum of the old bodies are kept.
int PhysicsScene::BuildBody(const std::vector<int>& parts, const std::vector<int>& old_bodies) {
  std::vector<Eigen::Isometry3d> T_world_part;
  for (int p : parts) T_world_part.push_back(PartPose(p));
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < parts.size(); ++k) {
    const auto& mp = parts_[parts[k]]->cls->mass;
    mass += mp.mass_kg;
    com += mp.mass_kg * (T_world_part[k] * mp.com_m);
  }
  com /= mass;
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < parts.size(); ++k) {
    const auto& mp = parts_[parts[k]]->cls->mass;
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
    const Body& b = *bodies_[ob];
    if (!b.rb || b.fixed || b.constrained) continue;
    const Eigen::Vector3d v = FromBt(b.rb->getLinearVelocity()), w = FromBt(b.rb->getAngularVelocity());
    const Eigen::Isometry3d T = BodyPose(b);
    const Eigen::Matrix3d I = T.rotation() * b.inertia.asDiagonal() * T.rotation().transpose();
    p_lin += b.mass * v;
    l_ang += I * w + b.mass * (T.translation() - com).cross(v);
  }

  const int index = static_cast<int>(bodies_.size());
  auto body = std::make_unique<Body>();
  body->parts = parts;
  body->mass = mass;
  body->inertia = principal.moments_kg_m2;
  body->compound = std::make_unique<btCompoundShape>();
  std::map<double, btSphereShape*> sphere_of;
  for (size_t k = 0; k < parts.size(); ++k) {
    Part& part = *parts_[parts[k]];
    part.T_body_part = T_world_body.inverse() * T_world_part[k];
    part.body = index;
    const geometry::PointCollider& fast = *part.cls->fast;
    btSphereShape*& sphere = sphere_of[fast.radius_m];
    if (!sphere) {
      body->spheres.push_back(std::make_unique<btSphereShape>(static_cast<btScalar>(fast.radius_m)));
      sphere = body->spheres.back().get();
    }
    for (const auto& c : fast.centres_m)
      body->compound->addChildShape(btTransform(btQuaternion::getIdentity(), ToBt(Eigen::Vector3d(part.T_body_part * c))),
                                    sphere);
  }
  btRigidBody::btRigidBodyConstructionInfo info(static_cast<btScalar>(mass), nullptr, body->compound.get(),
                                                ToBt(body->inertia));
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
  body->rb->setWorldTransform(ToBt(T_world_body));
  body->tag = Tag{Tag::kBody, index, -1, -1};
  for (int k = 0; k < body->compound->getNumChildShapes(); ++k)
    body->tag.reach_m = std::max(body->tag.reach_m, body->compound->getChildTransform(k).getOrigin().length() +
                                                        body->compound->getChildShape(k)->getMargin());
  body->rb->setUserPointer(&body->tag);
  if (!old_bodies.empty()) {
    const Eigen::Matrix3d I = principal.R_mesh_principal * body->inertia.asDiagonal() *
                              principal.R_mesh_principal.transpose();
    body->rb->setLinearVelocity(ToBt(Eigen::Vector3d(p_lin / mass)));
    body->rb->setAngularVelocity(ToBt(Eigen::Vector3d(I.inverse() * l_ang)));
  }
  // A hand that held either body holds the merged one.
  for (int ob : old_bodies) {
    Body& b = *bodies_[ob];
    for (int side = 0; side < 2; ++side)
      if (b.grasp[side].grasped() && !body->grasp[side].grasped()) body->grasp[side] = b.grasp[side];
    if (b.rb) world_->removeRigidBody(b.rb.get());
    b.rb.reset();
    b.compound.reset();
    b.spheres.clear();
    b.parts.clear();
    b.driver = -1;
  }
  world_->addRigidBody(body->rb.get(), kPartGroup, kPartMask);
  for (int side = 0; side < 2 && body->driver < 0; ++side)
    if (body->grasp[side].grasped() && hands_[side]) body->driver = side;
  if (body->driver >= 0) {
    body->T_palm_body = palm_[body->driver].inverse() * T_world_body;
    body->target = body->target_prev = T_world_body;
    body->rb->setGravity(btVector3(0, 0, 0));
  }
  bodies_.push_back(std::move(body));
  last_guidance_.resize(bodies_.size());
  return index;
}

void PhysicsScene::SetFixed(Body& b, bool fixed) {
  if (b.fixed == fixed || !b.rb) return;
  b.fixed = fixed;
  world_->removeRigidBody(b.rb.get());
  if (fixed) {
    b.rb->setMassProps(0, btVector3(0, 0, 0));
    b.rb->setCollisionFlags(b.rb->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    b.rb->setLinearVelocity(btVector3(0, 0, 0));
    b.rb->setAngularVelocity(btVector3(0, 0, 0));
    b.rb->setActivationState(DISABLE_DEACTIVATION);
  } else {
    b.rb->setCollisionFlags(b.rb->getCollisionFlags() & ~btCollisionObject::CF_KINEMATIC_OBJECT);
    b.rb->setMassProps(static_cast<btScalar>(b.mass), ToBt(b.inertia));
    b.rb->updateInertiaTensor();
    b.rb->forceActivationState(ACTIVE_TAG);
  }
  world_->addRigidBody(b.rb.get(), kPartGroup, kPartMask);
  if (fixed || b.driver >= 0) b.rb->setGravity(btVector3(0, 0, 0));
}

void PhysicsScene::SetPartPose(int part, const Eigen::Isometry3d& T_world_part) {
  Body& b = *bodies_[parts_[part]->body];
  b.rb->setWorldTransform(ToBt(Eigen::Isometry3d(T_world_part * parts_[part]->T_body_part.inverse())));
  b.rb->setInterpolationWorldTransform(b.rb->getWorldTransform());
}

void PhysicsScene::RemoveHand(int side) {
  hands_[side].reset();
}

// Bones as capsules between their joints (radius = half the bone width, at
// least 4 mm), the palm as a 24 mm thick box: geometry for ReadContacts(),
// not Bullet bodies (a hand never pushes parts).
void PhysicsScene::UpdateHand(int side, const democap::v1::Hand* hand) {
  if (!hands_[side]) {
    hands_[side] = std::make_unique<HandBodies>();
    for (int i = 0; i < kBonesPerHand; ++i)
      hands_[side]->tags[i] = Tag{Tag::kHandBone, -1, side, i == 20 ? kPalm : i / 4};
  }
  HandBodies& hb = *hands_[side];
  const double palm_w = hand->palm_width_m() > 0.02 ? hand->palm_width_m() : 0.085;
  palm_[side] = Eigen::Isometry3d::Identity();
  palm_[side].linear() = core::ToEigen(hand->palm_orientation()).normalized().toRotationMatrix();
  palm_[side].translation() = core::ToEigen(hand->palm_position_m());
  for (int i = 0; i < kBonesPerHand; ++i) {
    double length, radius;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    if (i == 20) {
      length = 0.09;
      radius = palm_w / 2;
      pose = palm_[side];
      hb.palm = pose;
      hb.palm_half = Eigen::Vector3d(radius, 0.012, length / 2);
    } else {
      const int d = i / 4, b = i % 4;
      if (d >= hand->digits_size() || b >= hand->digits(d).bones_size()) continue;
      const auto& bone = hand->digits(d).bones(b);
      const Eigen::Vector3d a = core::ToEigen(bone.prev_joint_m()), c = core::ToEigen(bone.next_joint_m());
      length = (c - a).norm();
      radius = std::max(0.004, bone.width_m() / 2);
      pose.translation() = (a + c) / 2;
      hb.prev[i] = a;
      hb.next[i] = c;
      if (length > 1e-6)
        pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), (c - a) / length).toRotationMatrix();
    }
    hb.present[i] = true;
    hb.length[i] = length;
    hb.radius[i] = radius;
  }
}

void PhysicsScene::ServoGrasped(double fraction) {
  const double h = kTickS / options_.substeps;
  for (auto& bp : bodies_) {
    Body& b = *bp;
    if (!b.rb || b.driver < 0 || b.fixed || b.constrained) continue;
    const Eigen::Isometry3d goal = Interpolate(b.target_prev, b.target, fraction);
    const Eigen::Isometry3d now = BodyPose(b);
    Eigen::Vector3d v = (goal.translation() - now.translation()) / h;
    const Eigen::AngleAxisd err(Eigen::Quaterniond(goal.rotation() * now.rotation().transpose()).normalized());
    Eigen::Vector3d w = err.axis() * (err.angle() / h);
    // No faster than the goal itself moves plus a catch-up speed: a body
    // blocked by another is pressed into it at about the hand's speed, not at
    // its growing error / 10 ms, which drove the sparse 200-sphere shells
    // through each other (8.7 mm into a heavy block pushed at 0.05 m/s).
    // A free body is on its goal every substep, so it still tracks exactly.
    const double goal_speed =
        (b.target.translation() - b.target_prev.translation()).norm() / kTickS;
    const double goal_turn =
        Eigen::AngleAxisd(b.target.rotation() * b.target_prev.rotation().transpose()).angle() /
        kTickS;
    const double v_max = goal_speed + kServoCatchUpM_S;
    const double w_max = goal_turn + kServoCatchUpRad_S;
    if (v.norm() > v_max) v *= v_max / v.norm();
    if (w.norm() > w_max) w *= w_max / w.norm();
    b.rb->setLinearVelocity(ToBt(v));
    b.rb->setAngularVelocity(ToBt(w));
    b.rb->activate(true);
  }
}

void PhysicsScene::NearCallback(btBroadphasePair& pair, btCollisionDispatcher& dispatcher,
                                const btDispatcherInfo& info) {
  const btCollisionObject* table = nullptr;
  const btRigidBody* body = nullptr;
  btScalar reach = 0;
  for (const btBroadphaseProxy* proxy : {pair.m_pProxy0, pair.m_pProxy1}) {
    const auto* object = static_cast<const btCollisionObject*>(proxy->m_clientObject);
    const auto* tag = static_cast<const Tag*>(object->getUserPointer());
    if (!tag) continue;
    if (tag->kind == Tag::kTable && dynamic_cast<const TableShape*>(object->getCollisionShape())) table = object;
    if (tag->kind == Tag::kBody) {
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
  const btScalar speed = body->getLinearVelocity().length() + body->getAngularVelocity().length() * reach +
                         body->getGravity().length() * h;
  auto* shape = const_cast<TableShape*>(static_cast<const TableShape*>(table->getCollisionShape()));
  shape->set_margin(std::min(kTableMarginM, kSpeculativeFloorM + kSpeculativeSafety * speed * h));
  btCollisionDispatcher::defaultNearCallback(pair, dispatcher, info);
  shape->set_margin(kTableMarginM);
}

// Per-finger contacts, by a query of our own on the point collider's sphere
// centres (the issue allows it; it replaced Bullet manifolds between hand
// bones and kinematic 1000-sphere sensor bodies, which were computed in
// every substep and cost up to 20 ms a tick with a hand inside the
// assembled airplane, thousands of capsule-sphere pairs). A free part's
// contacts come from its accurate level, a sphere touching a bone when their
// surfaces are within touch_distance_m; a grasped part's from its fast level
// within hold_tolerance.
void PhysicsScene::ReadContacts(std::vector<std::array<HandPartContacts, 2>>* contacts) const {
  contacts->assign(parts_.size(), {});
  for (size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = *parts_[i];
    if (Grasped(*bodies_[p.body]))
      LevelContacts(static_cast<int>(i), *p.cls->fast, p.hold_tolerance, &(*contacts)[i]);
    else
      LevelContacts(static_cast<int>(i), *p.cls->accurate, options_.touch_distance_m, &(*contacts)[i]);
  }
}

// A sphere of `level` touches a bone when the gap between their surfaces is
// at most `tolerance`; the finger's normal sums the directions from the
// touching spheres' centres to the bone (from the part towards the hand).
// The fast level's tolerance, its Poisson radius (~half its sphere
// spacing), covers the gaps a fingertip can sit in between 200 spheres:
// without it a steady grasp would flicker and release (the Interaction
// Engine likewise releases at a larger distance than it grasps).
// Spheres outside the hand's bounding box, and bones whose own box misses
// the sphere, are skipped before any distance is computed.
void PhysicsScene::LevelContacts(int part, const geometry::PointCollider& level, double tolerance,
                                 std::array<HandPartContacts, 2>* out) const {
  const Eigen::Isometry3d T = PartPose(part);
  const double reach = level.radius_m + tolerance;
  for (int side = 0; side < 2; ++side) {
    if (!hands_[side]) continue;
    const HandBodies& hb = *hands_[side];
    // Each bone's box, grown by the sphere radius and the tolerance.
    std::array<Eigen::AlignedBox3d, kBonesPerHand> box;
    Eigen::AlignedBox3d hand;
    for (int i = 0; i < kBonesPerHand; ++i) {
      if (!hb.present[i]) continue;
      Eigen::Vector3d ext;
      Eigen::Vector3d lo, hi;
      if (i == 20) {
        ext = hb.palm.rotation().cwiseAbs() * hb.palm_half;
        lo = hb.palm.translation() - ext;
        hi = hb.palm.translation() + ext;
      } else {
        ext = Eigen::Vector3d::Constant(hb.radius[i]);
        lo = hb.prev[i].cwiseMin(hb.next[i]) - ext;
        hi = hb.prev[i].cwiseMax(hb.next[i]) + ext;
      }
      box[i] = Eigen::AlignedBox3d(lo - Eigen::Vector3d::Constant(reach), hi + Eigen::Vector3d::Constant(reach));
      hand.extend(box[i]);
    }
    if (hand.isEmpty()) continue;
    HandPartContacts& c = (*out)[side];
    for (const auto& local : level.centres_m) {
      const Eigen::Vector3d s = T * local;
      if (!hand.contains(s)) continue;
      for (int i = 0; i < kBonesPerHand; ++i) {
        if (!hb.present[i] || !box[i].contains(s)) continue;
        Eigen::Vector3d closest;
        double r;
        if (i == 20) {
          const Eigen::Vector3d q = hb.palm.inverse() * s;
          closest = hb.palm * q.cwiseMax(-hb.palm_half).cwiseMin(hb.palm_half);
          r = 0;
        } else {
          const Eigen::Vector3d ab = hb.next[i] - hb.prev[i];
          const double len2 = ab.squaredNorm();
          const double t = len2 > 0 ? std::clamp((s - hb.prev[i]).dot(ab) / len2, 0.0, 1.0) : 0.0;
          closest = hb.prev[i] + t * ab;
          r = hb.radius[i];
        }
        const Eigen::Vector3d d = closest - s;
        const double gap = d.norm() - r - level.radius_m;
        if (gap > tolerance) continue;
        const int f = hb.tags[i].finger;
        c.touching[f] = true;
        if (d.norm() > 0) c.normal[f] += d.normalized();
      }
    }
  }
}

void PhysicsScene::StepWorldOnly() {
  const double h = kTickS / options_.substeps;
  for (int k = 0; k < options_.substeps; ++k) world_->stepSimulation(static_cast<btScalar>(h), 0);
}

// Grasps are per rigid body: the contacts of all its parts count together
// (grasping any part of an assembled body moves all of it).
void PhysicsScene::UpdateGrasps(const std::vector<std::array<HandPartContacts, 2>>& part_contacts,
                                democap::v1::Frame* frame) {
  for (size_t bi = 0; bi < bodies_.size(); ++bi) {
    Body& b = *bodies_[bi];
    if (!b.rb) continue;
    for (int side = 0; side < 2; ++side) {
      HandPartContacts c;
      for (int p : b.parts)
        for (int f = 0; f < 6; ++f)
          if (part_contacts[p][side].touching[f]) {
            c.touching[f] = true;
            c.normal[f] += part_contacts[p][side].normal[f];
          }
      const bool computed = hands_[side] && ComputedAsGrasping(c);
      if (!b.grasp[side].Update(computed)) continue;
      const std::string& root = parts_[b.parts[0]]->name;
      if (b.grasp[side].grasped()) {
        AddEvent(frame, democap::v1::EVENT_KIND_GRASP, root, std::string(SideName(side)) + " hand grasps " + root)
            ->set_hand(ProtoSide(side));
        if (b.driver < 0) {
          b.driver = side;
          b.T_palm_body = palm_[side].inverse() * BodyPose(b);
          b.target = b.target_prev = BodyPose(b);
          b.rb->setGravity(btVector3(0, 0, 0));
          b.rb->activate(true);
        }
      } else {
        AddEvent(frame, democap::v1::EVENT_KIND_RELEASE, root, std::string(SideName(side)) + " hand releases " + root)
            ->set_hand(ProtoSide(side));
        if (b.driver == side) {
          const int other = 1 - side;
          if (b.grasp[other].grasped() && hands_[other]) {
            b.driver = other;
            b.T_palm_body = palm_[other].inverse() * BodyPose(b);
            b.target = b.target_prev = BodyPose(b);
          } else {
            b.driver = -1;
            if (!b.fixed) b.rb->setGravity(world_->getGravity());
            b.rb->activate(true);
          }
        }
      }
    }
  }
}

// §II-B: each mate's conditions are evaluated every tick, in any order; a
// mate is made when all hold while one of its parts is held, if the order
// graph allows the join (§II-C); otherwise the attempt is REFUSED, once per
// approach.
void PhysicsScene::CheckMates(democap::v1::Frame* frame) {
  if (!order_) return;
  for (size_t mi = 0; mi < model_.mates.size(); ++mi) {
    const MateModel& m = model_.mates[mi];
    const std::string& name = m.spec.name();
    if (order_->mates_done().count(name)) continue;
    if (std::any_of(screws_.begin(), screws_.end(), [&](const auto& s) { return s->mate == static_cast<int>(mi); }))
      continue;
    Body& ba = *bodies_[parts_[m.part_a]->body];
    Body& bb = *bodies_[parts_[m.part_b]->body];
    if (&ba == &bb || (!Grasped(ba) && !Grasped(bb))) {
      mate_was_satisfied_[mi] = false;
      continue;
    }
    assembly::MateThresholds t = m.thresholds;
    t.theta1_deg = Threshold(t.theta1_deg, options_.overrides.theta1_deg);
    t.theta2_deg = Threshold(t.theta2_deg, options_.overrides.theta2_deg);
    t.radius_m = Threshold(t.radius_m, options_.overrides.radius_m);
    // A threaded mate is checked at the entry pose: the bolt backed out by the thread length.
    Eigen::Isometry3d desired = m.T_a_b;
    if (m.threaded) desired = desired * Eigen::Translation3d(0, m.thread_length_m, 0);
    const assembly::MateCheck check = assembly::CheckMate(PartPose(m.part_a), PartPose(m.part_b), desired, t);
    const bool now = check.all();
    const bool entered = now && !mate_was_satisfied_[mi];
    mate_was_satisfied_[mi] = now;
    if (!now) continue;
    std::vector<std::string> crossing;
    const bool allowed = model_.graph->CanJoin(*order_->SubAssemblyOf(m.spec.part_a()),
                                               *order_->SubAssemblyOf(m.spec.part_b()), order_->mates_done(),
                                               &crossing);
    if (!allowed) {
      if (entered) {
        auto* e = AddEvent(frame, democap::v1::EVENT_KIND_REFUSED, m.spec.part_b(),
                           "mate " + name + " is not allowed yet by the assembly order");
        e->set_other_part(m.spec.part_a());
        e->set_mate(name);
      }
      continue;
    }
    if (m.threaded) {
      auto joint = assembly::ScrewJoint::Make(m.pitch_m, m.thread_length_m);
      if (!joint.ok()) continue;  // validated at load
      auto s = std::make_unique<Screw>(Screw{static_cast<int>(mi), *joint, 0, std::nullopt});
      SetFixed(ba, true);
      bb.constrained = true;
      SetFixed(bb, true);
      SetPartPose(m.part_b, PartPose(m.part_a) * desired);
      screws_.push_back(std::move(s));
      auto* e = AddEvent(frame, democap::v1::EVENT_KIND_SCREW_PROGRESS, m.spec.part_b(),
                         m.spec.part_b() + " inserted into " + m.spec.part_a());
      e->set_other_part(m.spec.part_a());
      e->set_mate(name);
      e->set_value(0);
      continue;
    }
    // Snap B (and its body) to the exact mated pose, then merge.
    SetPartPose(m.part_b, PartPose(m.part_a) * m.T_a_b);
    std::vector<std::string> made;
    if (!order_->Join(*model_.graph, name, &made).ok()) continue;
    const int a_body = parts_[m.part_a]->body, b_body = parts_[m.part_b]->body;
    std::vector<int> members = bodies_[a_body]->parts;
    members.insert(members.end(), bodies_[b_body]->parts.begin(), bodies_[b_body]->parts.end());
    BuildBody(members, {a_body, b_body});
    for (const auto& made_mate : made) {
      auto* e = AddEvent(frame, democap::v1::EVENT_KIND_ASSEMBLED, m.spec.part_b(),
                         m.spec.part_b() + " assembled onto " + m.spec.part_a());
      e->set_other_part(m.spec.part_a());
      e->set_mate(made_mate);
    }
  }
}

// §II-F: an inserted bolt turns about its hole axis (its class y) when the
// hand holding it, or a screwdriver whose tip engages its head, turns; it
// advances pitch·θ/360 and is assembled when the advance reaches TL.
void PhysicsScene::DriveScrews(democap::v1::Frame* frame) {
  for (auto it = screws_.begin(); it != screws_.end();) {
    Screw& s = **it;
    const MateModel& m = model_.mates[s.mate];
    const Eigen::Isometry3d T_world_a = PartPose(m.part_a);
    const Eigen::Isometry3d T_world_bolt = PartPose(m.part_b);
    // The bolt's class y points from its tip to its head; it advances along
    // −y. Right-hand thread: turning positively about the direction of
    // advance (clockwise seen from the head) screws it in.
    const Eigen::Vector3d axis = T_world_bolt.rotation().col(1);
    const Eigen::Vector3d advance_dir = -axis;
    const Eigen::Vector3d head = T_world_bolt * m.drive_m;
    // What turns it: a screwdriver engaging the head, else the hand on the bolt.
    std::optional<Eigen::Quaterniond> driver;
    bool ratchet = false;
    for (size_t pi = 0; pi < parts_.size() && !driver; ++pi) {
      const Part& tool = *parts_[pi];
      if (!tool.cls->spec.tool() || !Grasped(*bodies_[tool.body])) continue;
      const Eigen::Isometry3d T_tool = PartPose(static_cast<int>(pi));
      const Eigen::Vector3d tip = T_tool * core::ToEigen(tool.cls->spec.tool_tip().position_m());
      const double angle = std::acos(std::clamp(std::abs(T_tool.rotation().col(1).dot(axis)), 0.0, 1.0));
      if ((tip - head).norm() <= options_.engage_distance_m && angle <= options_.engage_angle_deg * M_PI / 180) {
        driver = Eigen::Quaterniond(T_tool.rotation());
        ratchet = tool.cls->spec.ratchet();
      }
    }
    const Body& bolt_body = *bodies_[parts_[m.part_b]->body];
    if (!driver && bolt_body.driver >= 0 && hands_[bolt_body.driver])
      driver = Eigen::Quaterniond(palm_[bolt_body.driver].rotation());
    double turn = 0;
    if (driver && s.driver_prev) turn = assembly::TwistAboutAxisDeg(*s.driver_prev, *driver, advance_dir);
    if (ratchet && turn < 0) turn = 0;  // turned back, a ratchet slips
    s.driver_prev = driver;
    if (turn != 0) {
      s.joint.Rotate(turn);
      const double theta = s.joint.turns() * 360;
      const Eigen::Isometry3d entry = m.T_a_b * Eigen::Translation3d(0, m.thread_length_m - s.joint.advance_m(), 0) *
                                      Eigen::AngleAxisd(-theta * M_PI / 180, Eigen::Vector3d::UnitY());
      SetPartPose(m.part_b, T_world_a * entry);
      if (std::abs(theta - s.reported_deg) >= 90 || s.joint.done()) {
        s.reported_deg = theta;
        auto* e = AddEvent(frame, democap::v1::EVENT_KIND_SCREW_PROGRESS, m.spec.part_b(),
                           "advance " + std::to_string(s.joint.advance_m() * 1000) + " mm");
        e->set_other_part(m.spec.part_a());
        e->set_mate(m.spec.name());
        e->set_value(s.joint.advance_m());
      }
    }
    if (!s.joint.done()) {
      ++it;
      continue;
    }
    // Done: the bolt at its CAD pose (turned by whole turns only), one body with its target, target freed.
    SetPartPose(m.part_b, T_world_a * m.T_a_b *
                              Eigen::AngleAxisd(-s.joint.turns() * 2 * M_PI, Eigen::Vector3d::UnitY()));
    auto* done = AddEvent(frame, democap::v1::EVENT_KIND_SCREW_DONE, m.spec.part_b(),
                          m.spec.part_b() + " screwed home into " + m.spec.part_a());
    done->set_other_part(m.spec.part_a());
    done->set_mate(m.spec.name());
    done->set_value(s.joint.advance_m());
    std::vector<std::string> made;
    const std::string mate_name = m.spec.name();
    const int a_body = parts_[m.part_a]->body, b_body = parts_[m.part_b]->body;
    it = screws_.erase(it);
    if (!order_->Join(*model_.graph, mate_name, &made).ok()) continue;
    Body& ba = *bodies_[a_body];
    Body& bb = *bodies_[b_body];
    SetFixed(ba, false);
    bb.constrained = false;
    SetFixed(bb, false);
    std::vector<int> members = ba.parts;
    members.insert(members.end(), bb.parts.begin(), bb.parts.end());
    BuildBody(members, {a_body, b_body});
    for (const auto& made_mate : made) {
      auto* e = AddEvent(frame, democap::v1::EVENT_KIND_ASSEMBLED, m.spec.part_b(),
                         m.spec.part_b() + " assembled into " + m.spec.part_a());
      e->set_other_part(m.spec.part_a());
      e->set_mate(made_mate);
    }
  }
}

// §II-D: while a body is grasped, an arrow from the assembly centre of each
// of its parts that has a liaison the order allows now, to the partner's
// assembly centre; colour from the part's by the seed's rule, alpha 0.5.
// A tutorial cue when two bodies are held at once and the file has one.
void PhysicsScene::Guidance(democap::v1::Frame* frame) {
  std::vector<int> held;
  for (size_t bi = 0; bi < bodies_.size(); ++bi) {
    Body& b = *bodies_[bi];
    if (!b.rb) continue;
    std::string targets;
    if (Grasped(b) && order_) {
      for (const MateModel& m : model_.mates) {
        if (order_->mates_done().count(m.spec.name())) continue;
        const bool a_in = parts_[m.part_a]->body == static_cast<int>(bi);
        const bool b_in = parts_[m.part_b]->body == static_cast<int>(bi);
        if (a_in == b_in) continue;
        const int mine = a_in ? m.part_a : m.part_b, other = a_in ? m.part_b : m.part_a;
        if (!model_.graph->CanJoin(*order_->SubAssemblyOf(parts_[mine]->name),
                                   *order_->SubAssemblyOf(parts_[other]->name), order_->mates_done()))
          continue;
        auto* arrow = frame->add_arrows();
        arrow->set_from_instance(parts_[mine]->name);
        arrow->set_to_instance(parts_[other]->name);
        const auto centre = [&](int p) {
          return Eigen::Vector3d(PartPose(p) * core::ToEigen(parts_[p]->cls->spec.assembly_centre().position_m()));
        };
        core::ToProto(centre(mine), arrow->mutable_tail_m());
        core::ToProto(centre(other), arrow->mutable_head_m());
        *arrow->mutable_color() = assembly::ArrowColor(parts_[mine]->cls->spec.color());
        targets += (targets.empty() ? "" : ", ") + parts_[other]->name;
      }
    }
    if (!targets.empty() && targets != last_guidance_[bi])
      AddEvent(frame, democap::v1::EVENT_KIND_GUIDANCE, parts_[b.parts[0]]->name, "arrows to " + targets);
    last_guidance_[bi] = targets;
    if (Grasped(b)) held.push_back(static_cast<int>(bi));
  }
  std::string cue;
  for (size_t i = 0; i < held.size() && cue.empty(); ++i)
    for (size_t j = i + 1; j < held.size() && cue.empty(); ++j)
      for (int pa : bodies_[held[i]]->parts)
        for (int pb : bodies_[held[j]]->parts) {
          auto it = model_.tutorials.find(std::minmax(parts_[pa]->name, parts_[pb]->name));
          if (it == model_.tutorials.end() || !cue.empty()) continue;
          auto* t = frame->mutable_tutorial();
          t->set_part_a(it->first.first);
          t->set_part_b(it->first.second);
          t->set_media(it->second);
          cue = it->second;
        }
  if (!cue.empty() && cue != last_tutorial_)
    AddEvent(frame, democap::v1::EVENT_KIND_TUTORIAL, frame->tutorial().part_a(), "tutorial " + cue)
        ->set_other_part(frame->tutorial().part_b());
  last_tutorial_ = cue;
}

void PhysicsScene::Step(const core::TickHands& hands, democap::v1::Frame* frame) {
  palm_prev_ = palm_;
  for (int side = 0; side < 2; ++side) {
    const auto& hand = side == 0 ? hands.left : hands.right;
    if (hand)
      UpdateHand(side, &*hand);
    else
      RemoveHand(side);
  }
  for (auto& bp : bodies_) {
    Body& b = *bp;
    if (!b.rb || b.driver < 0) continue;
    b.target_prev = b.target;
    if (hands_[b.driver]) b.target = palm_[b.driver] * b.T_palm_body;  // a lost hand: hold still
  }
  const double h = kTickS / options_.substeps;
  for (int k = 0; k < options_.substeps; ++k) {
    ServoGrasped(static_cast<double>(k + 1) / options_.substeps);
    world_->stepSimulation(static_cast<btScalar>(h), 0);
  }

  std::vector<std::array<HandPartContacts, 2>> contacts;
  ReadContacts(&contacts);
  UpdateGrasps(contacts, frame);
  DriveScrews(frame);
  CheckMates(frame);
  Guidance(frame);

  for (size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = *parts_[i];
    const Body& b = *bodies_[p.body];
    auto* ps = frame->add_parts();
    ps->set_instance(p.name);
    *ps->mutable_pose() = core::ToProtoPose(PartPose(static_cast<int>(i)));
    ps->set_grasped_by(Holder(static_cast<int>(i)));
    ps->set_collider(Grasped(b) ? democap::v1::COLLIDER_LEVEL_FAST : democap::v1::COLLIDER_LEVEL_ACCURATE);
    ps->set_body(parts_[b.parts[0]]->name);
  }
  for (auto& hs : *frame->mutable_hands()) {
    const int side = hs.hand().side() == democap::v1::HAND_SIDE_LEFT ? 0 : 1;
    for (int f = 0; f < 6; ++f) {
      democap::v1::FingerContact* fc = nullptr;
      for (size_t i = 0; i < parts_.size(); ++i) {
        if (!contacts[i][side].touching[f]) continue;
        if (!fc) {
          fc = hs.add_contacts();
          fc->set_finger(static_cast<democap::v1::Finger>(f));
        }
        fc->add_parts(parts_[i]->name);
      }
    }
  }
}

std::unique_ptr<core::SceneSimulator> PhysicsAssemblyModel::NewScene(const core::SceneOverrides& overrides) const {
  PhysicsOptions options;
  options.overrides = overrides;
  return std::make_unique<PhysicsScene>(*this, options);
}

}  // namespace democap::scene
