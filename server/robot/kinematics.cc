#include "server/robot/kinematics.h"

#include <time.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <urdf_parser/urdf_parser.h>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>

namespace democap::robot {
namespace {

namespace fs = std::filesystem;

KDL::Frame ToKdl(const urdf::Pose& p) {
  return KDL::Frame(
      KDL::Rotation::Quaternion(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w),
      KDL::Vector(p.position.x, p.position.y, p.position.z));
}

Eigen::Isometry3d ToEigen(const KDL::Frame& f) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f.M(r, c);
    T.translation()[r] = f.p[r];
  }
  return T;
}

KDL::Frame ToKdl(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d& R = T.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(T.translation().x(), T.translation().y(), T.translation().z()));
}

Eigen::Isometry3d ToEigen(const urdf::Pose& p) { return ToEigen(ToKdl(p)); }

Result<Eigen::Isometry3d> PoseFromSpec(const democap::v1::Pose& pose, const std::string& field) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() =
      Eigen::Vector3d(pose.position_m().x(), pose.position_m().y(), pose.position_m().z());
  if (!pose.has_orientation()) return T;
  const auto& o = pose.orientation();
  Eigen::Quaterniond q(o.w(), o.x(), o.y(), o.z());
  if (std::abs(q.norm() - 1.0) > 1e-6) {
    std::ostringstream m;
    m << field << ".orientation: not a unit quaternion (norm " << q.norm() << ")";
    return InvalidArgument(m.str());
  }
  T.linear() = q.normalized().toRotationMatrix();
  return T;
}

// The mesh file named by a URDF <mesh filename>, relative to the URDF.
Result<std::string> ResolveMesh(const std::string& urdf_path, const std::string& filename) {
  std::string f = filename;
  if (f.rfind("file://", 0) == 0) f = f.substr(7);
  if (f.rfind("package://", 0) == 0) {
    return InvalidArgument("package:// URIs need ROS; give the mesh relative to the URDF: " + f);
  }
  fs::path p(f);
  if (p.is_relative()) p = fs::path(urdf_path).parent_path() / p;
  return p.lexically_normal().string();
}

double WrapNear(double q, double ref, const JointLimit& lim) {
  // The value q + 2πk within the limits nearest `ref` (q itself if none fits).
  const double two_pi = 2 * M_PI;
  double best = q;
  double best_d = std::numeric_limits<double>::infinity();
  const double k0 = std::round((ref - q) / two_pi);
  for (double k = k0 - 2; k <= k0 + 2; k += 1) {
    const double v = q + k * two_pi;
    if (v < lim.lower || v > lim.upper) continue;
    if (std::abs(v - ref) < best_d) {
      best_d = std::abs(v - ref);
      best = v;
    }
  }
  return best;
}

}  // namespace

RobotKinematics::RobotKinematics() : chain_(std::make_unique<KDL::Chain>()) {}
RobotKinematics::RobotKinematics(RobotKinematics&&) noexcept = default;
RobotKinematics& RobotKinematics::operator=(RobotKinematics&&) noexcept = default;
RobotKinematics::~RobotKinematics() = default;
RobotKinematics::RobotKinematics(const RobotKinematics& o)
    : name_(o.name_),
      chain_(std::make_unique<KDL::Chain>(*o.chain_)),
      limits_(o.limits_),
      link_names_(o.link_names_),
      link_meshes_(o.link_meshes_),
      T_cell_root_(o.T_cell_root_),
      T_root_base_(o.T_root_base_),
      T_flange_tcp_(o.T_flange_tcp_),
      home_(o.home_) {}
RobotKinematics& RobotKinematics::operator=(const RobotKinematics& o) {
  if (this != &o) *this = RobotKinematics(o);
  return *this;
}

Result<RobotKinematics> RobotKinematics::Load(const std::string& urdf_path,
                                              const democap::v1::RobotSpec& spec) {
  std::error_code ec;
  if (!fs::exists(urdf_path, ec)) return NotFound(urdf_path + ": no such URDF file");
  std::ifstream in(urdf_path);
  std::stringstream xml;
  xml << in.rdbuf();
  if (!in) return IoError(urdf_path + ": cannot read");
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml.str());
  if (!model) return InvalidArgument(urdf_path + ": not a valid URDF (urdfdom could not parse it)");

  RobotKinematics k;
  k.name_ = spec.name();
  const std::string root = model->getRoot()->name;
  const std::string base = spec.base_link().empty() ? root : spec.base_link();
  const std::string flange = spec.flange_link();
  if (flange.empty()) return InvalidArgument(urdf_path + ": flange_link: empty");
  if (!model->getLink(base)) {
    return InvalidArgument(urdf_path + ": base_link \"" + base + "\": no such link");
  }
  if (!model->getLink(flange)) {
    return InvalidArgument(urdf_path + ": flange_link \"" + flange + "\": no such link");
  }

  // Root -> base: fixed joints only (base_pose places the root).
  for (urdf::LinkConstSharedPtr l = model->getLink(base); l->name != root; l = l->getParent()) {
    const urdf::JointSharedPtr& j = l->parent_joint;
    if (j->type != urdf::Joint::FIXED) {
      return InvalidArgument(urdf_path + ": joint \"" + j->name +
                             "\" between the root and base_link \"" + base + "\" is not fixed");
    }
    k.T_root_base_ = ToEigen(j->parent_to_joint_origin_transform) * k.T_root_base_;
  }

  // Base -> flange, collected tip first.
  std::vector<urdf::JointSharedPtr> joints;
  for (urdf::LinkConstSharedPtr l = model->getLink(flange); l->name != base;) {
    if (!l->getParent()) {
      return InvalidArgument(urdf_path + ": flange_link \"" + flange +
                             "\" is not below base_link \"" + base + "\"");
    }
    joints.push_back(l->parent_joint);
    l = l->getParent();
  }
  k.link_names_.push_back(base);
  for (auto it = joints.rbegin(); it != joints.rend(); ++it) {
    const urdf::Joint& j = **it;
    const KDL::Frame F = ToKdl(j.parent_to_joint_origin_transform);
    const KDL::Vector axis = F.M * KDL::Vector(j.axis.x, j.axis.y, j.axis.z);
    KDL::Joint kj(j.name, KDL::Joint::Fixed);
    JointLimit lim;
    lim.joint = j.name;
    switch (j.type) {
      case urdf::Joint::FIXED:
        break;
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::CONTINUOUS:
      case urdf::Joint::PRISMATIC: {
        const bool prismatic = j.type == urdf::Joint::PRISMATIC;
        kj = KDL::Joint(j.name, F.p, axis, prismatic ? KDL::Joint::TransAxis : KDL::Joint::RotAxis);
        lim.prismatic = prismatic;
        if (!j.limits) return InvalidArgument(urdf_path + ": joint \"" + j.name + "\": no <limit>");
        if (j.type == urdf::Joint::CONTINUOUS) {
          lim.lower = -std::numeric_limits<double>::infinity();
          lim.upper = std::numeric_limits<double>::infinity();
        } else {
          lim.lower = j.limits->lower;
          lim.upper = j.limits->upper;
          if (!(lim.lower < lim.upper)) {
            return InvalidArgument(urdf_path + ": joint \"" + j.name +
                                   "\": limit lower must be below upper");
          }
        }
        lim.velocity = j.limits->velocity;
        if (!(lim.velocity > 0)) {
          return InvalidArgument(urdf_path + ": joint \"" + j.name +
                                 "\": limit velocity must be > 0");
        }
        k.limits_.push_back(lim);
        break;
      }
      default:
        return InvalidArgument(urdf_path + ": joint \"" + j.name +
                               "\": only revolute, continuous, prismatic and fixed joints");
    }
    k.chain_->addSegment(KDL::Segment(j.child_link_name, kj, F));
    k.link_names_.push_back(j.child_link_name);
  }

  for (const std::string& link_name : k.link_names_) {
    urdf::LinkConstSharedPtr link = model->getLink(link_name);
    for (const urdf::VisualSharedPtr& v : link->visual_array) {
      if (!v || !v->geometry || v->geometry->type != urdf::Geometry::MESH) continue;
      const auto* m = static_cast<const urdf::Mesh*>(v->geometry.get());
      Result<std::string> path = ResolveMesh(urdf_path, m->filename);
      if (!path.ok()) {
        return Status(path.status().code(),
                      urdf_path + ": link \"" + link_name + "\": " + path.status().message());
      }
      if (m->scale.x != m->scale.y || m->scale.x != m->scale.z) {
        return InvalidArgument(urdf_path + ": link \"" + link_name + "\": mesh " + m->filename +
                               ": non-uniform scale");
      }
      if (!fs::exists(*path, ec)) {
        return NotFound(urdf_path + ": link \"" + link_name + "\": mesh file " + *path +
                        " does not exist");
      }
      Result<geometry::TriangleMesh> mesh = geometry::LoadMesh(*path, m->scale.x);
      if (!mesh.ok()) {
        return Status(mesh.status().code(),
                      urdf_path + ": link \"" + link_name + "\": " + mesh.status().message());
      }
      const Eigen::Isometry3d T_link_visual = ToEigen(v->origin);
      for (Eigen::Vector3d& p : mesh->vertices_m) p = T_link_visual * p;
      k.link_meshes_.push_back({link_name, *path, std::move(*mesh)});
    }
  }

  Result<Eigen::Isometry3d> base_pose = PoseFromSpec(spec.base_pose(), "base_pose");
  if (!base_pose.ok()) return base_pose.status();
  Result<Eigen::Isometry3d> tcp = PoseFromSpec(spec.tcp_offset(), "tcp_offset");
  if (!tcp.ok()) return tcp.status();
  k.T_cell_root_ = *base_pose;
  k.T_flange_tcp_ = *tcp;

  k.home_ = Eigen::VectorXd::Zero(k.dof());
  if (spec.home_rad_size() != 0 && spec.home_rad_size() != k.dof()) {
    std::ostringstream m;
    m << urdf_path << ": home_rad: " << spec.home_rad_size() << " values for " << k.dof()
      << " joints";
    return InvalidArgument(m.str());
  }
  for (int i = 0; i < k.dof(); ++i) {
    const JointLimit& lim = k.limits_[i];
    if (spec.home_rad_size() > 0) {
      k.home_[i] = spec.home_rad(i);
      if (k.home_[i] < lim.lower || k.home_[i] > lim.upper) {
        std::ostringstream m;
        m << urdf_path << ": home_rad[" << i << "] = " << k.home_[i] << " outside joint \""
          << lim.joint << "\"'s limits [" << lim.lower << ", " << lim.upper << "]";
        return InvalidArgument(m.str());
      }
    } else {
      k.home_[i] = std::clamp(0.0, lim.lower, lim.upper);
    }
  }
  return k;
}

std::vector<std::string> RobotKinematics::joint_names() const {
  std::vector<std::string> names;
  for (const JointLimit& l : limits_) names.push_back(l.joint);
  return names;
}

bool RobotKinematics::WithinLimits(const Eigen::VectorXd& q, double slack) const {
  for (int i = 0; i < dof(); ++i) {
    if (q[i] < limits_[i].lower - slack || q[i] > limits_[i].upper + slack) return false;
  }
  return true;
}

namespace {
KDL::JntArray ToJnt(const Eigen::VectorXd& q) {
  KDL::JntArray a(q.size());
  a.data = q;
  return a;
}
}  // namespace

Eigen::Isometry3d RobotKinematics::Fk(const Eigen::VectorXd& q) const {
  if (q.size() != dof()) std::abort();
  KDL::ChainFkSolverPos_recursive fk(*chain_);
  KDL::Frame f;
  fk.JntToCart(ToJnt(q), f);
  return T_cell_root_ * T_root_base_ * ToEigen(f) * T_flange_tcp_;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> RobotKinematics::Jacobian(const Eigen::VectorXd& q) const {
  if (q.size() != dof()) std::abort();
  KDL::ChainFkSolverPos_recursive fk(*chain_);
  KDL::Frame f;
  fk.JntToCart(ToJnt(q), f);
  KDL::ChainJntToJacSolver solver(*chain_);
  KDL::Jacobian jac(dof());
  solver.JntToJac(ToJnt(q), jac);
  // KDL: base frame, reference point the flange origin; move it to the TCP.
  const Eigen::Isometry3d T_base_flange = ToEigen(f);
  const Eigen::Vector3d flange_to_tcp = T_base_flange.linear() * T_flange_tcp_.translation();
  jac.changeRefPoint(KDL::Vector(flange_to_tcp.x(), flange_to_tcp.y(), flange_to_tcp.z()));
  const Eigen::Matrix3d R = (T_cell_root_ * T_root_base_).linear();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, dof());
  J.topRows<3>() = R * jac.data.topRows<3>();
  J.bottomRows<3>() = R * jac.data.bottomRows<3>();
  return J;
}

std::vector<Eigen::Isometry3d> RobotKinematics::LinkPoses(const Eigen::VectorXd& q) const {
  if (q.size() != dof()) std::abort();
  KDL::ChainFkSolverPos_recursive fk(*chain_);
  const Eigen::Isometry3d T_cell_base = T_cell_root_ * T_root_base_;
  std::vector<Eigen::Isometry3d> poses{T_cell_base};
  const KDL::JntArray qa = ToJnt(q);
  for (unsigned s = 0; s < chain_->getNrOfSegments(); ++s) {
    KDL::Frame f;
    fk.JntToCart(qa, f, static_cast<int>(s) + 1);
    poses.push_back(T_cell_base * ToEigen(f));
  }
  return poses;
}

std::vector<ChainSegment> RobotKinematics::Segments() const {
  std::vector<ChainSegment> out;
  int q = 0;
  for (unsigned s = 0; s < chain_->getNrOfSegments(); ++s) {
    const KDL::Segment& seg = chain_->getSegment(s);
    const KDL::Joint& j = seg.getJoint();
    ChainSegment c;
    c.link = seg.getName();
    c.joint = j.getName();
    // Load builds each movable joint about an axis through the origin of
    // the joint frame, so the tip frame at q = 0 is the URDF origin.
    const KDL::Frame F = seg.getFrameToTip();
    c.T_parent_joint = ToEigen(F);
    if (j.getType() == KDL::Joint::RotAxis || j.getType() == KDL::Joint::TransAxis) {
      c.type = j.getType() == KDL::Joint::RotAxis ? ChainSegment::Type::kRevolute
                                                  : ChainSegment::Type::kPrismatic;
      const KDL::Vector a = F.M.Inverse() * j.JointAxis();
      c.axis = Eigen::Vector3d(a.x(), a.y(), a.z()).normalized();
      c.q_index = q++;
    }
    out.push_back(std::move(c));
  }
  return out;
}

Result<Eigen::VectorXd> RobotKinematics::Ik(const Eigen::Isometry3d& T_cell_tcp,
                                            const Eigen::VectorXd& seed,
                                            const IkOptions& options) const {
  if (seed.size() != dof()) std::abort();
  // The budget is this thread's CPU time: the same answer on a loaded machine.
  const auto cpu_s = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
  };
  const double start = cpu_s();
  const Eigen::Isometry3d T_base_flange =
      (T_cell_root_ * T_root_base_).inverse() * T_cell_tcp * T_flange_tcp_.inverse();
  const KDL::Frame goal = ToKdl(T_base_flange);
  Eigen::Matrix<double, 6, 1> L = Eigen::Matrix<double, 6, 1>::Ones();
  KDL::ChainIkSolverPos_LMA lma(*chain_, L, 1e-10, 100, 1e-15);
  std::mt19937 rng(options.seed);

  double best_pos = std::numeric_limits<double>::infinity();
  double best_rot = std::numeric_limits<double>::infinity();
  std::string best_limit;  // the joint out of limits of a solution that fit the pose
  KDL::JntArray q_init(dof()), q_out(dof());
  for (int attempt = 0; attempt <= options.max_restarts; ++attempt) {
    if (attempt == 0) {
      q_init.data = seed;
    } else {
      if (cpu_s() - start > options.time_budget_s) break;
      for (int i = 0; i < dof(); ++i) {
        const double lo = std::isfinite(limits_[i].lower) ? limits_[i].lower : -M_PI;
        const double hi = std::isfinite(limits_[i].upper) ? limits_[i].upper : M_PI;
        q_init(i) = std::uniform_real_distribution<double>(lo, hi)(rng);
      }
    }
    lma.CartToJnt(q_init, goal, q_out);
    Eigen::VectorXd q = q_out.data;
    for (int i = 0; i < dof(); ++i) {
      if (!limits_[i].prismatic) q[i] = WrapNear(q[i], seed[i], limits_[i]);
    }
    const Eigen::Isometry3d T = Fk(q);
    const double pos = (T.translation() - T_cell_tcp.translation()).norm();
    const double rot = Eigen::AngleAxisd(T.linear().transpose() * T_cell_tcp.linear()).angle();
    const bool fits =
        pos <= options.position_tolerance_m && rot <= options.orientation_tolerance_rad;
    if (fits && WithinLimits(q)) return q;
    if (fits) {
      for (int i = 0; i < dof(); ++i) {
        if (q[i] < limits_[i].lower || q[i] > limits_[i].upper) best_limit = limits_[i].joint;
      }
    }
    if (pos + rot < best_pos + best_rot) {
      best_pos = pos;
      best_rot = rot;
    }
  }
  std::ostringstream m;
  m.precision(4);
  m << "no joint configuration of " << name_ << " reaches the pose: best residual "
    << best_pos * 1e3 << " mm, " << best_rot * 180 / M_PI << " deg";
  if (!best_limit.empty())
    m << " (a configuration reaching it exceeds joint \"" << best_limit << "\")";
  return FailedPrecondition(m.str());
}

}  // namespace democap::robot
