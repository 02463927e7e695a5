// A serial robot arm from its URDF (workcell paper §5; issue 12 item 3):
// the chain from the spec's base link to its flange link read with urdfdom
// and converted to an orocos KDL chain by our own converter, the link meshes
// (through assimp, geometry/mesh.h), forward kinematics and Jacobian of the
// tool centre point (TCP) in the cell frame, joint limits, and a position IK
// for single poses (KDL's Levenberg-Marquardt with equal weights plus seeded
// random restarts within a time budget).
//
// Frames: T_cell_root = spec.base_pose (the URDF's root link in the cell);
// the chain runs from spec.base_link (default: the root) to
// spec.flange_link; T_flange_tcp = spec.tcp_offset. Joint values are the
// URDF's (radians; metres for prismatic joints), base to tip.
//
// A RobotKinematics is immutable after Load: every method is const and safe
// to call from any thread at once (solvers are built per call).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "democap/v1/workcell.pb.h"
#include "server/common/status.h"
#include "server/geometry/mesh.h"

namespace KDL {
class Chain;
}

namespace democap::robot {

// A movable joint's URDF limits (effort is ignored). A continuous joint has
// lower = -inf, upper = +inf.
struct JointLimit {
  std::string joint;
  double lower = 0;
  double upper = 0;
  double velocity = 0;  // rad/s (m/s), > 0
  bool prismatic = false;
};

// A link's visual mesh, in the link's frame (URDF <visual><origin> applied).
struct LinkMesh {
  std::string link;
  std::string path;  // the file as resolved relative to the URDF
  geometry::TriangleMesh mesh;
};

// One segment of the chain, as the URDF gives it, for drawing the robot
// elsewhere (the web viewer's forward kinematics): T_parent_link(q) =
// T_parent_joint · motion(axis, q).
struct ChainSegment {
  enum class Type { kFixed, kRevolute, kPrismatic };  // continuous: kRevolute
  std::string link;                                   // the child link
  std::string joint;                                  // its parent joint
  Type type = Type::kFixed;
  Eigen::Isometry3d T_parent_joint = Eigen::Isometry3d::Identity();  // at q = 0
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();                   // unit, joint frame
  int q_index = -1;  // into the joint vector; -1 for a fixed joint
};

// Position IK settings; see RobotKinematics::Ik.
struct IkOptions {
  uint32_t seed = 1;            // std::mt19937 for the random restarts
  double time_budget_s = 0.01;  // the calling thread's CPU time, all restarts
  int max_restarts = 500;
  double position_tolerance_m = 1e-6;  // a solution's TCP position residual
  double orientation_tolerance_rad = 1e-6;
};

class RobotKinematics {
 public:
  // Reads `urdf_path` (urdfdom), builds the chain spec.base_link ->
  // spec.flange_link, loads every link's visual meshes (file names relative
  // to the URDF's folder; `file://` accepted) and applies spec.base_pose and
  // spec.tcp_offset. Errors name the file and the cause: NotFound for a
  // missing URDF or mesh file (naming the link and the mesh), InvalidArgument
  // for an unparsable URDF, an unknown base or flange link, a flange not
  // below the base, a movable joint between the root and the base, a joint
  // type other than revolute, continuous, prismatic or fixed, a movable
  // joint without limits or with velocity <= 0, a non-uniform mesh scale or
  // a non-unit quaternion in the spec.
  static Result<RobotKinematics> Load(const std::string& urdf_path,
                                      const democap::v1::RobotSpec& spec);

  RobotKinematics(RobotKinematics&&) noexcept;
  RobotKinematics& operator=(RobotKinematics&&) noexcept;
  RobotKinematics(const RobotKinematics&);
  RobotKinematics& operator=(const RobotKinematics&);
  ~RobotKinematics();

  const std::string& name() const { return name_; }
  int dof() const { return static_cast<int>(limits_.size()); }
  std::vector<std::string> joint_names() const;
  const std::vector<JointLimit>& limits() const { return limits_; }
  // The spec's home_rad, or the zero configuration clamped into the limits.
  const Eigen::VectorXd& home() const { return home_; }
  // True when every q[i] lies within its limits widened by `slack`.
  bool WithinLimits(const Eigen::VectorXd& q, double slack = 0) const;

  // TCP in the cell frame. q.size() must equal dof() (checked; a mismatch
  // is a bug and aborts).
  Eigen::Isometry3d Fk(const Eigen::VectorXd& q) const;
  // Geometric Jacobian of the TCP in the cell frame: rows 0-2 the TCP's
  // linear velocity, rows 3-5 the angular velocity, per unit joint rate.
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jacobian(const Eigen::VectorXd& q) const;
  // T_cell_link of every link from the base link to the flange (the base
  // first), for drawing and collision checks; names in link_names() order.
  std::vector<Eigen::Isometry3d> LinkPoses(const Eigen::VectorXd& q) const;
  const std::vector<std::string>& link_names() const { return link_names_; }
  const std::vector<LinkMesh>& link_meshes() const { return link_meshes_; }
  // The chain base to flange, one entry per link after the base
  // (link_names()[1..]), read from the KDL chain.
  std::vector<ChainSegment> Segments() const;
  // The base link in the cell: T_cell_root() times the URDF's fixed joints
  // from the root to the base (LinkPoses(q)[0] for every q).
  Eigen::Isometry3d T_cell_base() const { return T_cell_root_ * T_root_base_; }

  const Eigen::Isometry3d& T_cell_root() const { return T_cell_root_; }
  const Eigen::Isometry3d& T_flange_tcp() const { return T_flange_tcp_; }

  // A joint configuration whose TCP is at T_cell_tcp within the options'
  // tolerances and within the joint limits: LMA (KDL ChainIkSolverPos_LMA,
  // weights 1 on position in metres and orientation in radians; at most 100
  // iterations an attempt) from `seed`,
  // then from uniform random configurations within the limits until the
  // budget or the restarts run out. Revolute joints are moved by ±2π into
  // their limits, toward the seed, where that fits. The seed's solution is
  // returned when it converges (in practice the nearest), else the first
  // random restart's.
  // FailedPrecondition when none is found, naming the best residual
  // (position in mm, orientation in degrees) and, when its only fault was a
  // limit, the joint.
  Result<Eigen::VectorXd> Ik(const Eigen::Isometry3d& T_cell_tcp, const Eigen::VectorXd& seed,
                             const IkOptions& options = {}) const;

 private:
  RobotKinematics();

  std::string name_;
  std::unique_ptr<KDL::Chain> chain_;  // base_link -> flange_link
  std::vector<JointLimit> limits_;
  std::vector<std::string> link_names_;
  std::vector<LinkMesh> link_meshes_;
  Eigen::Isometry3d T_cell_root_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_root_base_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_flange_tcp_ = Eigen::Isometry3d::Identity();
  Eigen::VectorXd home_;
};

}  // namespace democap::robot
