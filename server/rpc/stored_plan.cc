#include "server/rpc/stored_plan.h"

#include <memory>

#include "server/core/transforms.h"
#include "server/scene/assembly_model.h"

namespace democap::rpc {

Result<StoredPlan> BuildStoredPlan(core::SessionManager* m, const std::string& session_id,
                                   const analysis::PlanOptions& options, const std::string& what,
                                   bool allow_changed_assembly) {
  StoredPlan out;
  auto session = m->Get(session_id);
  if (!session.ok()) return session.status();
  out.session = std::move(session).value();
  if (out.session.status() == democap::v1::SESSION_STATUS_LIVE)
    return FailedPrecondition("session " + out.session.id() + " is live; end it before " + what);
  DEMOCAP_RETURN_IF_ERROR(m->CheckAssemblyUnchanged(out.session, allow_changed_assembly, what));
  Status parse;
  Status s =
      m->db().ReadFrames(std::stoll(out.session.id()), 0, -1, [&](const storage::FrameRecord& rec) {
        out.frames.emplace_back();
        if (!out.frames.back().ParseFromString(rec.data)) {
          parse = Internal("stored frame of tick " + std::to_string(rec.tick) + " does not parse");
          return false;
        }
        return true;
      });
  if (!s.ok()) return s;
  if (!parse.ok()) return parse;
  // Grasp contacts go onto the parts' meshes, as GetAssembly serves them.
  analysis::PlanModel plan_model;
  std::shared_ptr<const core::AssemblyModel> keep;
  if (auto model = m->catalog().Find(out.session.assembly()); model.ok()) {
    keep = *model;
    if (const auto* physics = dynamic_cast<const scene::PhysicsAssemblyModel*>(keep.get());
        physics && physics->graph)
      plan_model.graph = &*physics->graph;
    const democap::v1::Assembly& a = (*model)->proto;
    for (const auto& inst : a.instances()) {
      for (const auto& cls : a.classes()) {
        if (cls.name() != inst.part_class()) continue;
        analysis::PartMesh& mesh = plan_model.part_meshes[inst.name()];
        for (const auto& v : cls.vertices_m()) mesh.vertices_m.emplace_back(v.x(), v.y(), v.z());
        mesh.indices.assign(cls.indices().begin(), cls.indices().end());
        geometry::TriangleMesh& tm = out.part_meshes[inst.name()];
        tm.vertices_m = mesh.vertices_m;
        for (size_t i = 0; i + 2 < mesh.indices.size(); i += 3) {
          tm.triangles.emplace_back(static_cast<int>(mesh.indices[i]),
                                    static_cast<int>(mesh.indices[i + 1]),
                                    static_cast<int>(mesh.indices[i + 2]));
        }
      }
    }
  }
  auto plan = analysis::BuildAssemblyPlan(out.session.id(), out.session.assembly(), out.frames, {},
                                          options, plan_model);
  if (!plan.ok()) return plan.status();
  out.plan = std::move(plan).value();
  return out;
}

StoredPartPoses::StoredPartPoses(const std::vector<democap::v1::Frame>& frames) {
  for (const auto& f : frames) by_tick_[f.tick()] = &f;
}

Result<Eigen::Isometry3d> StoredPartPoses::operator()(const std::string& part, int64_t tick) const {
  auto it = by_tick_.find(tick);
  if (it == by_tick_.end())
    return NotFound("no stored frame at tick " + std::to_string(tick) + " (for part '" + part +
                    "')");
  for (const auto& p : it->second->parts())
    if (p.instance() == part) return core::ToEigen(p.pose());
  return NotFound("part '" + part + "' is not in the frame of tick " + std::to_string(tick));
}

}  // namespace democap::rpc
