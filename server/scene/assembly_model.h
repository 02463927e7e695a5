// An assembly loaded from its folder: part classes with mesh, mass
// properties and both point-collider levels, and the instances placed in the
// scene. Immutable once loaded and shared by every session of the assembly
// (the model of the model/state split); NewScene() makes a session's world.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/assembly_spec.pb.h"
#include "server/assembly/and_or_graph.h"
#include "server/assembly/mate_condition.h"
#include "server/common/environment.h"
#include "server/common/status.h"
#include "server/core/catalog.h"
#include "server/core/scene_simulator.h"
#include "server/geometry/mass_properties.h"
#include "server/geometry/mesh.h"
#include "server/geometry/point_collider.h"
#include "server/geometry/point_collider_cache.h"

namespace democap::scene {

struct PartClassModel {
  democap::v1::PartClassSpec spec;
  geometry::TriangleMesh mesh;  // class frame, metres
  geometry::MassProperties mass;
  Eigen::Isometry3d T_class_body;           // principal frame at the centre of mass
  Eigen::Vector3d inertia_kg_m2;            // principal moments
  const geometry::PointCollider* accurate;  // owned by the loader's cache
  const geometry::PointCollider* fast;
  // A sphere holding both colliders' sphere centres (class frame; centred on
  // their bounding box): the contact query skips a part whose sphere misses
  // a hand's box.
  Eigen::Vector3d centres_centre_m = Eigen::Vector3d::Zero();
  double centres_radius_m = 0;
};

struct PartInstanceModel {
  std::string name;
  int part_class = 0;  // index into classes
  Eigen::Isometry3d T_world_initial;
};

struct MateModel {
  democap::v1::MateSpec spec;
  int part_a = 0, part_b = 0;  // instance indices
  Eigen::Isometry3d T_a_b;     // desired pose of B in A's class frame
  assembly::MateThresholds thresholds;
  bool threaded = false;
  double pitch_m = 0, thread_length_m = 0;  // of B's class, threaded mates
  Eigen::Vector3d drive_m =
      Eigen::Vector3d::Zero();  // B's drive point (class frame), threaded mates
};

class PhysicsAssemblyModel final : public core::AssemblyModel {
 public:
  std::unique_ptr<core::SceneSimulator> NewScene(
      const core::SceneOverrides& overrides = {}) const override;

  democap::v1::AssemblySpec spec;
  std::string folder;
  std::vector<PartClassModel> classes;
  std::vector<PartInstanceModel> instances;
  std::vector<MateModel> mates;
  std::optional<assembly::AndOrGraph> graph;  // absent when there are no mates
  std::map<std::pair<std::string, std::string>, std::string> tutorials;  // sorted pair -> media
  std::shared_ptr<geometry::PointColliderCache> cache;  // keeps the colliders alive
  // The table and the hands' collision geometry (the capture setup's).
  Environment environment;
};

}  // namespace democap::scene
