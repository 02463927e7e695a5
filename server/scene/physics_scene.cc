#include "server/scene/physics_scene.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>

#include "server/common/clock.h"
#include "server/core/transforms.h"

namespace democap::scene {
namespace {

// Collision filter groups: the accurate colliders meet hands only.
enum Group : int { kTableGroup = 1, kPartGroup = 2, kSensorGroup = 4, kHandGroup = 8 };
constexpr int kPartMask = kTableGroup | kPartGroup | kHandGroup;
constexpr int kSensorMask = kHandGroup;
constexpr int kHandMask = kSensorGroup | kPartGroup;
constexpr int kTableMask = kPartGroup;
constexpr int kPalm = 5;
constexpr int kBonesPerHand = 21;  // 5 digits x 4 bones + palm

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

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double f) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = a.translation() + f * (b.translation() - a.translation());
  out.linear() = Eigen::Quaterniond(a.rotation()).slerp(f, Eigen::Quaterniond(b.rotation())).toRotationMatrix();
  return out;
}

void MakeKinematic(btRigidBody* body) {
  body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT |
                          btCollisionObject::CF_NO_CONTACT_RESPONSE);
  body->setActivationState(DISABLE_DEACTIVATION);
}

const char* SideName(int side) { return side == 0 ? "left" : "right"; }

}  // namespace

struct PhysicsScene::Tag {
  enum Kind { kTable, kPartBody, kPartSensor, kHandBone } kind = kTable;
  int part = -1;
  int side = -1;
  int finger = -1;  // 0..4 digits, 5 palm
};

struct PhysicsScene::Part {
  const PartClassModel* cls = nullptr;
  std::string name;
  std::unique_ptr<physics::PointColliderShape> fast, accurate;
  std::unique_ptr<btRigidBody> body;    // dynamic, fast collider
  std::unique_ptr<btRigidBody> sensor;  // kinematic, contact-only, accurate collider
  Tag body_tag, sensor_tag;
  std::array<GraspHysteresis, 2> grasp;
  int driver = -1;  // side whose palm the part follows, -1 free
  Eigen::Isometry3d T_palm_body = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d target_prev = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3d> fast_centres_body;  // fast collider sphere centres, body frame
  double fast_radius = 0;
  double hold_tolerance = 0;
  bool grasped() const { return grasp[0].grasped() || grasp[1].grasped(); }
};

struct PhysicsScene::HandBodies {
  std::array<std::unique_ptr<btCollisionShape>, kBonesPerHand> shapes;
  std::array<std::unique_ptr<btRigidBody>, kBonesPerHand> bodies;
  std::array<Tag, kBonesPerHand> tags;
  std::array<double, kBonesPerHand> length{}, radius{};
  std::array<Eigen::Vector3d, kBonesPerHand> prev{}, next{};  // bone joints, world
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  Eigen::Vector3d palm_half = Eigen::Vector3d::Zero();
};

PhysicsScene::PhysicsScene(const PhysicsAssemblyModel& model, PhysicsOptions options)
    : model_(model), options_(options) {
  config_ = std::make_unique<btDefaultCollisionConfiguration>();
  dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
  broadphase_ = std::make_unique<btDbvtBroadphase>();
  solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
  world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(),
                                                     config_.get());
  world_->setGravity(btVector3(0, static_cast<btScalar>(-options_.gravity_m_s2), 0));

  // The table: top face at y = 0, 1.2 m x 0.8 m; a floor 0.75 m below catches what falls off.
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
  add_static(std::make_unique<btBoxShape>(btVector3(0.6f, 0.025f, 0.4f)), btVector3(0, -0.025f, 0));
  add_static(std::make_unique<btStaticPlaneShape>(btVector3(0, 1, 0), 0), btVector3(0, -0.75f, 0));

  for (size_t i = 0; i < model_.instances.size(); ++i) {
    const auto& inst = model_.instances[i];
    const PartClassModel& cls = model_.classes[inst.part_class];
    auto p = std::make_unique<Part>();
    p->cls = &cls;
    p->name = inst.name;
    const Eigen::Isometry3d T_body_class = cls.T_class_body.inverse();
    p->fast = physics::MakeCompoundShape(*cls.fast, T_body_class);
    p->accurate = physics::MakeCompoundShape(*cls.accurate, T_body_class);
    for (const auto& c : cls.fast->centres_m) p->fast_centres_body.push_back(T_body_class * c);
    p->fast_radius = cls.fast->radius_m;
    p->hold_tolerance = cls.fast->poisson_radius_m;
    const btVector3 inertia(cls.inertia_kg_m2.x(), cls.inertia_kg_m2.y(), cls.inertia_kg_m2.z());
    btRigidBody::btRigidBodyConstructionInfo info(static_cast<btScalar>(cls.mass.mass_kg), nullptr,
                                                  p->fast->shape(), inertia);
    info.m_friction = 0.8f;
    info.m_rollingFriction = 0.001f;
    info.m_linearDamping = 0.05f;
    info.m_angularDamping = 0.05f;
    p->body = std::make_unique<btRigidBody>(info);
    const Eigen::Isometry3d T_world_body = inst.T_world_initial * cls.T_class_body;
    p->body->setWorldTransform(ToBt(T_world_body));
    p->body_tag = Tag{Tag::kPartBody, static_cast<int>(i), -1, -1};
    p->body->setUserPointer(&p->body_tag);
    world_->addRigidBody(p->body.get(), kPartGroup, kPartMask);

    btRigidBody::btRigidBodyConstructionInfo sinfo(0, nullptr, p->accurate->shape());
    p->sensor = std::make_unique<btRigidBody>(sinfo);
    MakeKinematic(p->sensor.get());
    p->sensor->setWorldTransform(ToBt(T_world_body));
    p->sensor_tag = Tag{Tag::kPartSensor, static_cast<int>(i), -1, -1};
    p->sensor->setUserPointer(&p->sensor_tag);
    world_->addRigidBody(p->sensor.get(), kSensorGroup, kSensorMask);
    parts_.push_back(std::move(p));
  }
}

PhysicsScene::~PhysicsScene() {
  RemoveHand(0);
  RemoveHand(1);
  for (auto& p : parts_) {
    world_->removeRigidBody(p->sensor.get());
    world_->removeRigidBody(p->body.get());
  }
  for (auto& b : static_bodies_) world_->removeRigidBody(b.get());
}

Eigen::Isometry3d PhysicsScene::BodyPose(const Part& p) const { return FromBt(p.body->getWorldTransform()); }

Eigen::Isometry3d PhysicsScene::PartPose(int part) const {
  const Part& p = *parts_[part];
  return BodyPose(p) * p.cls->T_class_body.inverse();
}

democap::v1::GraspHolder PhysicsScene::Holder(int part) const {
  const Part& p = *parts_[part];
  const bool l = p.grasp[0].grasped(), r = p.grasp[1].grasped();
  return l && r ? democap::v1::GRASP_HOLDER_BOTH
         : l    ? democap::v1::GRASP_HOLDER_LEFT
         : r    ? democap::v1::GRASP_HOLDER_RIGHT
                : democap::v1::GRASP_HOLDER_NONE;
}

void PhysicsScene::RemoveHand(int side) {
  if (!hands_[side]) return;
  for (auto& b : hands_[side]->bodies)
    if (b) world_->removeRigidBody(b.get());
  hands_[side].reset();
}

// Bones as capsules between their joints (radius = half the bone width, at
// least 4 mm), the palm as a 24 mm thick box; all kinematic, contact-only.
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
    const bool reshape = !hb.shapes[i] || std::abs(hb.length[i] - length) > 0.001 ||
                         std::abs(hb.radius[i] - radius) > 0.001;
    if (reshape) {
      if (hb.bodies[i]) world_->removeRigidBody(hb.bodies[i].get());
      if (i == 20)
        hb.shapes[i] = std::make_unique<btBoxShape>(btVector3(radius, 0.012, length / 2));
      else if (length < 1e-4)
        hb.shapes[i] = std::make_unique<btSphereShape>(radius);
      else
        hb.shapes[i] = std::make_unique<btCapsuleShapeZ>(radius, length);
      hb.length[i] = length;
      hb.radius[i] = radius;
      btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, hb.shapes[i].get());
      hb.bodies[i] = std::make_unique<btRigidBody>(info);
      MakeKinematic(hb.bodies[i].get());
      hb.bodies[i]->setUserPointer(&hb.tags[i]);
      hb.bodies[i]->setWorldTransform(ToBt(pose));
      world_->addRigidBody(hb.bodies[i].get(), kHandGroup, kHandMask);
    }
    hb.bodies[i]->setWorldTransform(ToBt(pose));
    hb.bodies[i]->setInterpolationWorldTransform(ToBt(pose));
  }
}

void PhysicsScene::ServoGrasped(double fraction) {
  const double h = kTickS / options_.substeps;
  for (auto& pp : parts_) {
    Part& p = *pp;
    if (p.driver < 0) continue;
    const Eigen::Isometry3d goal = Interpolate(p.target_prev, p.target, fraction);
    const Eigen::Isometry3d now = BodyPose(p);
    const Eigen::Vector3d v = (goal.translation() - now.translation()) / h;
    const Eigen::AngleAxisd err(Eigen::Quaterniond(goal.rotation() * now.rotation().transpose()).normalized());
    const Eigen::Vector3d w = err.axis() * (err.angle() / h);
    p.body->setLinearVelocity(btVector3(v.x(), v.y(), v.z()));
    p.body->setAngularVelocity(btVector3(w.x(), w.y(), w.z()));
    p.body->activate(true);
  }
}

void PhysicsScene::ReadContacts(std::vector<std::array<HandPartContacts, 2>>* contacts) {
  contacts->assign(parts_.size(), {});
  const int n = dispatcher_->getNumManifolds();
  for (int i = 0; i < n; ++i) {
    btPersistentManifold* m = dispatcher_->getManifoldByIndexInternal(i);
    if (m->getNumContacts() == 0) continue;
    const auto* a = static_cast<const Tag*>(m->getBody0()->getUserPointer());
    const auto* b = static_cast<const Tag*>(m->getBody1()->getUserPointer());
    if (!a || !b) continue;
    const bool part_is_b = a->kind == Tag::kHandBone;
    const Tag* hand = part_is_b ? a : b;
    const Tag* part = part_is_b ? b : a;
    if (hand->kind != Tag::kHandBone || (part->kind != Tag::kPartBody && part->kind != Tag::kPartSensor)) continue;
    const Part& p = *parts_[part->part];
    // Free parts: the accurate collider's manifolds. Grasped: FastContacts().
    if (part->kind != Tag::kPartSensor || p.grasped()) continue;
    HandPartContacts& c = (*contacts)[part->part][hand->side];
    for (int j = 0; j < m->getNumContacts(); ++j) {
      const btManifoldPoint& pt = m->getContactPoint(j);
      if (pt.getDistance() > options_.touch_distance_m) continue;
      // m_normalWorldOnB points from B towards A.
      const Eigen::Vector3d normal = FromBt(pt.m_normalWorldOnB) * (part_is_b ? 1.0 : -1.0);
      c.touching[hand->finger] = true;
      c.normal[hand->finger] += normal;
    }
  }
  for (size_t i = 0; i < parts_.size(); ++i)
    if (parts_[i]->grasped()) FastContacts(static_cast<int>(i), &(*contacts)[i]);
}

// While grasped, finger contacts come from the fast collider by a query of
// our own: a segment within hold_tolerance (the fast level's Poisson radius,
// ~half its sphere spacing) of a sphere still touches. The 200 spheres leave
// gaps a fingertip can sit in; without the tolerance a steady grasp would
// flicker and release (the Interaction Engine likewise releases at a larger
// distance than it grasps).
void PhysicsScene::FastContacts(int part, std::array<HandPartContacts, 2>* out) const {
  const Part& p = *parts_[part];
  const Eigen::Isometry3d T = BodyPose(p);
  for (int side = 0; side < 2; ++side) {
    if (!hands_[side]) continue;
    const HandBodies& hb = *hands_[side];
    HandPartContacts& c = (*out)[side];
    for (const auto& local : p.fast_centres_body) {
      const Eigen::Vector3d s = T * local;
      for (int i = 0; i < kBonesPerHand; ++i) {
        if (!hb.bodies[i]) continue;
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
        const double gap = d.norm() - r - p.fast_radius;
        if (gap > p.hold_tolerance) continue;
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

void PhysicsScene::Step(const core::TickHands& hands, democap::v1::Frame* frame) {
  const int64_t tick = frame->tick();
  for (int side = 0; side < 2; ++side) {
    const auto& hand = side == 0 ? hands.left : hands.right;
    if (hand)
      UpdateHand(side, &*hand);
    else
      RemoveHand(side);
  }
  for (auto& pp : parts_) {
    Part& p = *pp;
    if (p.driver < 0) continue;
    p.target_prev = p.target;
    if (hands_[p.driver]) p.target = palm_[p.driver] * p.T_palm_body;  // a lost hand: hold still
  }
  const double h = kTickS / options_.substeps;
  for (int k = 0; k < options_.substeps; ++k) {
    ServoGrasped(static_cast<double>(k + 1) / options_.substeps);
    for (auto& p : parts_) p->sensor->setWorldTransform(p->body->getWorldTransform());
    world_->stepSimulation(static_cast<btScalar>(h), 0);
  }
  for (auto& p : parts_) p->sensor->setWorldTransform(p->body->getWorldTransform());

  std::vector<std::array<HandPartContacts, 2>> contacts;
  ReadContacts(&contacts);

  // Grasp decisions with the 5-frame hysteresis; the collider level and the
  // driving hand change exactly on the deciding frame.
  for (size_t i = 0; i < parts_.size(); ++i) {
    Part& p = *parts_[i];
    for (int side = 0; side < 2; ++side) {
      const bool computed = hands_[side] && ComputedAsGrasping(contacts[i][side]);
      if (!p.grasp[side].Update(computed)) continue;
      auto* e = frame->add_events();
      e->set_tick(tick);
      e->set_hand(side == 0 ? democap::v1::HAND_SIDE_LEFT : democap::v1::HAND_SIDE_RIGHT);
      e->set_part(p.name);
      if (p.grasp[side].grasped()) {
        e->set_kind(democap::v1::EVENT_KIND_GRASP);
        e->set_detail(std::string(SideName(side)) + " hand grasps " + p.name);
        if (p.driver < 0) {
          p.driver = side;
          p.T_palm_body = palm_[side].inverse() * BodyPose(p);
          p.target = p.target_prev = BodyPose(p);
          p.body->setGravity(btVector3(0, 0, 0));
          p.body->activate(true);
        }
      } else {
        e->set_kind(democap::v1::EVENT_KIND_RELEASE);
        e->set_detail(std::string(SideName(side)) + " hand releases " + p.name);
        if (p.driver == side) {
          const int other = 1 - side;
          if (p.grasp[other].grasped() && hands_[other]) {
            p.driver = other;
            p.T_palm_body = palm_[other].inverse() * BodyPose(p);
            p.target = p.target_prev = BodyPose(p);
          } else {
            p.driver = -1;
            p.body->setGravity(world_->getGravity());
            p.body->activate(true);
          }
        }
      }
    }
  }

  for (size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = *parts_[i];
    auto* ps = frame->add_parts();
    ps->set_instance(p.name);
    *ps->mutable_pose() = core::ToProtoPose(PartPose(static_cast<int>(i)));
    ps->set_grasped_by(Holder(static_cast<int>(i)));
    ps->set_collider(p.grasped() ? democap::v1::COLLIDER_LEVEL_FAST : democap::v1::COLLIDER_LEVEL_ACCURATE);
    ps->set_body(p.name);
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

std::unique_ptr<core::SceneSimulator> PhysicsAssemblyModel::NewScene(const core::SceneOverrides&) const {
  return std::make_unique<PhysicsScene>(*this);
}

}  // namespace democap::scene
