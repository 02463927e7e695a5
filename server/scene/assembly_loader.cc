#include "server/scene/assembly_loader.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "server/common/text_proto_errors.h"
#include "server/core/transforms.h"

namespace democap::scene {
namespace {

namespace fs = std::filesystem;

Status PoseOk(const std::string& where, const democap::v1::Pose& p) {
  const auto& v = p.position_m();
  if (!std::isfinite(v.x()) || !std::isfinite(v.y()) || !std::isfinite(v.z()))
    return InvalidArgument(where + ".position_m: not finite");
  if (p.has_orientation()) {
    const auto& q = p.orientation();
    const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6)
      return InvalidArgument(where + ".orientation: not a unit quaternion (norm " +
                             std::to_string(n) + ")");
  }
  return Status::Ok();
}

Result<std::vector<double>> Numbers(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    double d = std::strtod(item.c_str(), &end);
    if (item.empty() || *end || !std::isfinite(d) || d <= 0)
      return InvalidArgument("'" + item + "' is not a positive number");
    out.push_back(d);
  }
  return out;
}

Result<geometry::TriangleMesh> LoadClassMesh(const std::string& where, const std::string& folder,
                                             const democap::v1::PartClassSpec& c) {
  const std::string& m = c.mesh();
  const double scale = c.scale_to_m() == 0 ? 1.0 : c.scale_to_m();
  if (m.empty()) return InvalidArgument(where + ".mesh: missing");
  if (!(scale > 0) || !std::isfinite(scale))
    return InvalidArgument(where + ".scale_to_m: must be positive");
  for (const char* prim : {"box:", "cylinder:"}) {
    if (m.rfind(prim, 0) != 0) continue;
    auto nums = Numbers(m.substr(std::string(prim).size()));
    if (!nums.ok()) return InvalidArgument(where + ".mesh: " + nums.status().message());
    geometry::TriangleMesh mesh;
    if (std::string(prim) == "box:") {
      if (nums->size() != 3) return InvalidArgument(where + ".mesh: box needs 3 half extents");
      mesh = geometry::MakeBox(Eigen::Vector3d((*nums)[0], (*nums)[1], (*nums)[2]) * scale);
    } else {
      if (nums->size() != 2)
        return InvalidArgument(where + ".mesh: cylinder needs radius and half height");
      mesh = geometry::MakeCylinder((*nums)[0] * scale, (*nums)[1] * scale, 48);
    }
    return mesh;
  }
  auto mesh = geometry::LoadMesh((fs::path(folder) / m).string(), scale);
  if (!mesh.ok()) return Status(mesh.status().code(), where + ".mesh: " + mesh.status().message());
  return mesh;
}

}  // namespace

Result<std::shared_ptr<PhysicsAssemblyModel>> BuildAssemblyModel(
    const democap::v1::AssemblySpec& spec, const std::string& folder, const std::string& file,
    std::shared_ptr<geometry::PointColliderCache> cache) {
  auto model = std::make_shared<PhysicsAssemblyModel>();
  model->spec = spec;
  model->folder = folder;
  model->cache = cache;
  model->name = spec.name().empty() ? fs::path(folder).filename().string() : spec.name();
  model->description = spec.description();
  if (spec.classes_size() == 0)
    return InvalidArgument(file + ": classes: an assembly needs at least one part class");
  std::map<std::string, int> class_index;
  for (int i = 0; i < spec.classes_size(); ++i) {
    const auto& c = spec.classes(i);
    const std::string where = file + ": classes[" + std::to_string(i) + "]";
    if (c.name().empty()) return InvalidArgument(where + ".name: missing");
    if (class_index.count(c.name()))
      return InvalidArgument(where + ".name: class '" + c.name() + "' defined twice");
    class_index[c.name()] = i;
    if (c.density_kg_m3() < 0 || c.mass_kg() < 0)
      return InvalidArgument(where + ": density_kg_m3 and mass_kg must not be negative");
    if (c.density_kg_m3() > 0 && c.mass_kg() > 0)
      return InvalidArgument(where + ": give density_kg_m3 or mass_kg, not both");
    const auto& col = c.collider();
    if (col.accurate_count() < 0 || col.fast_count() < 0 || col.sphere_radius_m() < 0)
      return InvalidArgument(where + ".collider: counts and radius must not be negative");
    for (uint32_t ch : {c.color().r(), c.color().g(), c.color().b()})
      if (ch > 255) return InvalidArgument(where + ".color: channels are 0..255");
    DEMOCAP_RETURN_IF_ERROR(PoseOk(where + ".assembly_centre", c.assembly_centre()));
    auto mesh = LoadClassMesh(where, folder, c);
    if (!mesh.ok()) return mesh.status();
    PartClassModel pc;
    pc.spec = c;
    pc.mesh = std::move(mesh).value();
    auto mass =
        c.mass_kg() > 0
            ? geometry::ComputeMassProperties(pc.mesh, geometry::Mass{c.mass_kg()})
            : geometry::ComputeMassProperties(
                  pc.mesh, geometry::Density{c.density_kg_m3() > 0 ? c.density_kg_m3() : 700.0});
    if (!mass.ok())
      return Status(mass.status().code(), where + ".mesh: " + mass.status().message());
    pc.mass = *mass;
    if (!pc.mass.warning.empty()) SPDLOG_WARN("{}.mesh: {}", where, pc.mass.warning);
    pc.T_class_body = geometry::PrincipalFrame(pc.mass);
    pc.inertia_kg_m2 = geometry::PrincipalAxes(pc.mass.inertia_com_kg_m2).moments_kg_m2;
    geometry::PointColliderOptions accurate, fast;
    accurate.count = col.accurate_count() ? col.accurate_count() : geometry::kAccuratePointCount;
    fast.count = col.fast_count() ? col.fast_count() : geometry::kFastPointCount;
    accurate.sphere_radius_m = fast.sphere_radius_m =
        col.sphere_radius_m() > 0 ? col.sphere_radius_m() : geometry::kDefaultSphereRadiusM;
    accurate.seed = fast.seed = col.seed() ? col.seed() : 1;
    auto a = cache->Get(pc.mesh, accurate);
    if (!a.ok()) return Status(a.status().code(), where + ".collider: " + a.status().message());
    auto f = cache->Get(pc.mesh, fast);
    if (!f.ok()) return Status(f.status().code(), where + ".collider: " + f.status().message());
    pc.accurate = *a;
    pc.fast = *f;
    Eigen::AlignedBox3d box;
    for (const auto* level : {pc.accurate, pc.fast})
      for (const auto& centre : level->centres_m) box.extend(centre);
    if (!box.isEmpty()) {
      pc.centres_centre_m = box.center();
      for (const auto* level : {pc.accurate, pc.fast})
        for (const auto& centre : level->centres_m)
          pc.centres_radius_m =
              std::max(pc.centres_radius_m, (centre - pc.centres_centre_m).norm());
    }
    model->classes.push_back(std::move(pc));
  }
  std::map<std::string, int> instance_index;
  for (int i = 0; i < spec.instances_size(); ++i) {
    const auto& in = spec.instances(i);
    const std::string where = file + ": instances[" + std::to_string(i) + "]";
    if (in.name().empty()) return InvalidArgument(where + ".name: missing");
    if (instance_index.count(in.name()))
      return InvalidArgument(where + ".name: instance '" + in.name() + "' defined twice");
    auto it = class_index.find(in.part_class());
    if (it == class_index.end())
      return InvalidArgument(where + ".part_class: unknown class '" + in.part_class() + "'");
    DEMOCAP_RETURN_IF_ERROR(PoseOk(where + ".initial_pose", in.initial_pose()));
    instance_index[in.name()] = i;
    model->instances.push_back(
        PartInstanceModel{in.name(), it->second, core::ToEigen(in.initial_pose())});
  }
  if (model->instances.empty())
    return InvalidArgument(file + ": instances: an assembly needs at least one instance");
  for (int i = 0; i < spec.mates_size(); ++i) {
    const auto& m = spec.mates(i);
    const std::string where = file + ": mates[" + std::to_string(i) + "]";
    if (m.name().empty()) return InvalidArgument(where + ".name: missing");
    auto a = instance_index.find(m.part_a()), b = instance_index.find(m.part_b());
    if (a == instance_index.end())
      return InvalidArgument(where + ".part_a: unknown part '" + m.part_a() + "'");
    if (b == instance_index.end())
      return InvalidArgument(where + ".part_b: unknown part '" + m.part_b() + "'");
    if (a->second == b->second)
      return InvalidArgument(where + ".part_b: a part cannot mate with itself");
    DEMOCAP_RETURN_IF_ERROR(PoseOk(where + ".b_in_a", m.b_in_a()));
    if (Status t = assembly::ValidateThresholds(m); !t.ok())
      return InvalidArgument(where + "." + t.message());
    MateModel mm;
    mm.spec = m;
    mm.part_a = a->second;
    mm.part_b = b->second;
    mm.T_a_b = core::ToEigen(m.b_in_a());
    mm.thresholds = assembly::ThresholdsOf(m);
    mm.threaded = m.kind() == democap::v1::MateSpec::KIND_THREADED;
    if (mm.threaded) {
      const auto& bolt = model->classes[model->instances[mm.part_b].part_class].spec;
      if (!(bolt.thread().pitch_m() > 0) || !(bolt.thread().length_m() > 0))
        return InvalidArgument(where + ".kind: threaded, but class '" + bolt.name() +
                               "' has no thread { pitch_m length_m }");
      mm.pitch_m = bolt.thread().pitch_m();
      mm.thread_length_m = bolt.thread().length_m();
      if (bolt.thread().has_drive_m()) {
        mm.drive_m = core::ToEigen(bolt.thread().drive_m());
      } else {
        // The head's top on the axis: the mesh's highest point along class y.
        double top = 0;
        for (const auto& v : model->classes[model->instances[mm.part_b].part_class].mesh.vertices_m)
          top = std::max(top, v.y());
        mm.drive_m = Eigen::Vector3d(0, top, 0);
      }
    }
    model->mates.push_back(std::move(mm));
  }
  if (spec.mates_size() > 0) {
    auto graph = assembly::AndOrGraph::FromSpec(spec);
    if (!graph.ok()) return Status(graph.status().code(), file + ": " + graph.status().message());
    model->graph = std::move(graph).value();
    model->proto.set_and_or_graph_json(model->graph->ToJson());
    model->proto.set_and_or_graph_dot(model->graph->ToDot());
  }
  for (const auto& m : spec.mates()) model->proto.add_mates(m.name());
  for (const auto& mm : model->mates) {
    auto* info = model->proto.add_mate_info();
    info->set_name(mm.spec.name());
    info->set_part_a(mm.spec.part_a());
    info->set_part_b(mm.spec.part_b());
    *info->mutable_b_in_a() = core::ToProtoPose(mm.T_a_b);
    info->set_threaded(mm.threaded);
    info->set_pitch_m(mm.pitch_m);
    info->set_thread_length_m(mm.thread_length_m);
    info->set_theta1_deg(mm.thresholds.theta1_deg);
    info->set_theta2_deg(mm.thresholds.theta2_deg);
    info->set_radius_m(mm.thresholds.radius_m);
    for (const auto& p : spec.precedence())
      if (p.mate() == mm.spec.name())
        for (const auto& a : p.after()) info->add_after(a);
  }
  // Content hash: FNV-1a 64 over the spec and every class mesh's hash.
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const std::string& bytes) {
    for (unsigned char ch : bytes) h = (h ^ ch) * 1099511628211ull;
  };
  mix(spec.SerializeAsString());
  for (const auto& pc : model->classes) mix(geometry::MeshHash(pc.mesh));
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  model->proto.set_content_hash(hex);
  for (int i = 0; i < spec.tutorials_size(); ++i) {
    const auto& t = spec.tutorials(i);
    const std::string where = file + ": tutorials[" + std::to_string(i) + "]";
    if (!instance_index.count(t.part_a()) || !instance_index.count(t.part_b()))
      return InvalidArgument(where + ": unknown part '" +
                             (instance_index.count(t.part_a()) ? t.part_b() : t.part_a()) + "'");
    model->tutorials[std::minmax(t.part_a(), t.part_b())] = t.media();
  }

  // What GetAssembly returns: meshes, colours, frames, initial poses.
  model->proto.set_name(model->name);
  model->proto.set_description(model->description);
  for (const auto& pc : model->classes) {
    auto* c = model->proto.add_classes();
    c->set_name(pc.spec.name());
    *c->mutable_color() = pc.spec.color();
    if (c->color().alpha() == 0) c->mutable_color()->set_alpha(1.0);
    for (const auto& v : pc.mesh.vertices_m) core::ToProto(v, c->add_vertices_m());
    for (const auto& t : pc.mesh.triangles)
      for (int k = 0; k < 3; ++k) c->add_indices(static_cast<uint32_t>(t[k]));
    *c->mutable_assembly_frame() = pc.spec.assembly_centre();
    c->set_tool(pc.spec.tool());
    *c->mutable_tool_tip() = pc.spec.tool_tip();
    c->set_ratchet(pc.spec.ratchet());
    for (const auto& mm : model->mates)
      if (mm.threaded && &model->classes[model->instances[mm.part_b].part_class] == &pc)
        core::ToProto(mm.drive_m, c->mutable_drive_m());
  }
  for (const auto& in : spec.instances()) {
    auto* p = model->proto.add_instances();
    p->set_name(in.name());
    p->set_part_class(in.part_class());
    *p->mutable_initial_pose() = core::ToProtoPose(core::ToEigen(in.initial_pose()));
  }
  return model;
}

Result<std::shared_ptr<PhysicsAssemblyModel>> LoadAssemblyFolder(
    const std::string& folder, std::shared_ptr<geometry::PointColliderCache> cache) {
  const fs::path path = fs::path(folder) / "assembly.textproto";
  const std::string file = (fs::path(folder).filename() / "assembly.textproto").string();
  std::ifstream in(path);
  if (!in) return NotFound(path.string() + ": cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  democap::v1::AssemblySpec spec;
  google::protobuf::TextFormat::Parser parser;
  FirstTextProtoError errors;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text.str(), &spec))
    return InvalidArgument(file + ": " + (errors.first.empty() ? "does not parse" : errors.first));
  return BuildAssemblyModel(spec, folder, file, std::move(cache));
}

Result<std::unique_ptr<core::Catalog>> LoadCatalog(const std::string& dir) {
  auto catalog = std::make_unique<core::Catalog>();
  if (dir.empty()) return catalog;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFound("--catalog " + dir + ": not a folder");
  auto cache = std::make_shared<geometry::PointColliderCache>();
  std::vector<fs::path> folders;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory() && fs::exists(e.path() / "assembly.textproto"))
      folders.push_back(e.path());
  std::sort(folders.begin(), folders.end());
  for (const auto& f : folders) {
    auto model = LoadAssemblyFolder(f.string(), cache);
    if (!model.ok()) return model.status();
    DEMOCAP_RETURN_IF_ERROR(catalog->Add(*model));
    SPDLOG_INFO("catalog: assembly '{}' ({} classes, {} parts)", (*model)->name,
                (*model)->classes.size(), (*model)->instances.size());
  }
  return catalog;
}

}  // namespace democap::scene
