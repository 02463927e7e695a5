// Test-only: the airplane's plan from its scripted demonstration, run
// in-process on the physical scene (tests/scene/airplane_script.h), and the
// stored part poses of its frames (what PartPoseAt serves).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "server/analysis/assembly_plan.h"
#include "server/robot/compile.h"
#include "tests/scene/airplane_script.h"
#include "tests/scene/scene_harness.h"

namespace democap::robot::testing {

struct ScriptedCapture {
  std::vector<democap::v1::Frame> frames;
  democap::v1::AssemblyPlan plan;
  std::map<int64_t, size_t> at;  // tick -> index into frames
  PartMeshes meshes;             // instance -> its class's mesh

  PartPoseAt PartPoses() const {
    return [this](const std::string& part, int64_t tick) -> Result<Eigen::Isometry3d> {
      auto it = at.find(tick);
      if (it == at.end()) return NotFound("no frame at tick " + std::to_string(tick));
      for (const auto& p : frames[it->second].parts()) {
        if (p.instance() != part) continue;
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        const auto& ps = p.pose();
        T.translation() =
            Eigen::Vector3d(ps.position_m().x(), ps.position_m().y(), ps.position_m().z());
        T.linear() = Eigen::Quaterniond(ps.orientation().w(), ps.orientation().x(),
                                        ps.orientation().y(), ps.orientation().z())
                         .normalized()
                         .toRotationMatrix();
        return T;
      }
      return NotFound("no part " + part);
    };
  }
};

// The catalog's assembly `name` demonstrated by the scripted hand in
// `order`, then its plan (contacts on the parts' meshes). Fails the test and
// returns an empty plan when anything does not build.
inline ScriptedCapture Capture(const std::string& name, const std::vector<std::string>& order) {
  ScriptedCapture c;
  auto model =
      scene::LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/" + name,
                                democap::testing::SharedColliderCache());
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  if (!model.ok()) return c;
  const auto script = democap::testing::ScriptAssembly(**model, order);
  democap::testing::SceneDriver d(**model);
  for (const auto& h : script) c.frames.push_back(d.StepRight(h));
  for (int i = 0; i < 50; ++i) c.frames.push_back(d.StepRight(std::nullopt));
  for (size_t i = 0; i < c.frames.size(); ++i) c.at[c.frames[i].tick()] = i;
  analysis::PlanModel pm;
  for (const auto& inst : (*model)->instances) {
    const auto& mesh = (*model)->classes[inst.part_class].mesh;
    c.meshes[inst.name] = mesh;
    analysis::PartMesh& m = pm.part_meshes[inst.name];
    m.vertices_m = mesh.vertices_m;
    for (const auto& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) m.indices.push_back(static_cast<uint32_t>(t[k]));
    }
  }
  auto plan = analysis::BuildAssemblyPlan("scripted", name, c.frames, {}, {}, pm);
  EXPECT_TRUE(plan.ok()) << plan.status().ToString();
  if (plan.ok()) c.plan = std::move(*plan);
  return c;
}

}  // namespace democap::robot::testing
