// The demo assemblies (server/catalog/airplane and cassette): the committed
// meshes are what the generator writes and closed solids; the kits load, rest
// on the table apart and within reach; in the assembled configuration (every
// mate at its b_in_a) parts touch and do not interpenetrate, bolts point into
// their holes; masses are those of small plastic parts and steel fasteners,
// and every part is thick enough for the point collider's spheres.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "server/catalog/tools/catalog_meshes.h"
#include "server/core/transforms.h"
#include "server/geometry/mesh.h"
#include "server/geometry/point_collider.h"
#include "server/scene/assembly_loader.h"
#include "tests/geometry/geometry_test_util.h"

namespace democap::catalog {
namespace {

namespace fs = std::filesystem;
using geometry::TriangleMesh;
using geometry::testing::DistanceToMesh;
using geometry::testing::WindingNumber;
using scene::PhysicsAssemblyModel;

const fs::path kCatalog = fs::path(DEMOCAP_SOURCE_DIR) / "server" / "catalog";

constexpr double kMaxPenetrationM = 0.0005;  // parts in the assembled pose
constexpr double kTouchM = 0.001;            // mated parts are at most this far apart
constexpr double kMinGapM = 0.03;            // between parts of the kit on the table

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// ---- The generator ----

TEST(CatalogMeshes, GeneratorReproducesTheCommittedFilesByteForByte) {
  const fs::path dir = geometry::testing::ScratchDir();
  const std::string command = std::string("'") + DEMOCAP_MAKE_CATALOG + "' '" + dir.string() + "'";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::set<std::string> generated;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).generic_string();
    generated.insert(rel);
    ASSERT_TRUE(fs::exists(kCatalog / rel)) << rel << " is generated but not committed";
    EXPECT_TRUE(Slurp(e.path()) == Slurp(kCatalog / rel))
        << rel << " differs from the generator's output: run democap-make-catalog server/catalog";
  }
  EXPECT_EQ(generated.size(), 12u);
  // And no committed mesh is stale (left over from a part that is gone).
  for (const char* folder : {"airplane", "cassette"}) {
    for (const auto& e : fs::directory_iterator(kCatalog / folder)) {
      if (e.path().extension() != ".obj") continue;
      const std::string rel = std::string(folder) + "/" + e.path().filename().string();
      EXPECT_TRUE(generated.count(rel)) << rel << " is committed but not generated";
    }
  }
}

TEST(CatalogMeshes, GeneratorRejectsBadUsage) {
  const std::string command = std::string("'") + DEMOCAP_MAKE_CATALOG + "' 2>/dev/null";
  const int status = std::system(command.c_str());
  ASSERT_NE(status, -1);
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

TEST(CatalogMeshes, EveryCommittedMeshIsAClosedSolidAsGenerated) {
  for (const auto& m : CatalogMeshes()) {
    SCOPED_TRACE(m.path);
    auto loaded = geometry::LoadMesh((kCatalog / m.path).string(), 0.001);
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    const auto topology = geometry::AnalyzeTopology(*loaded);
    EXPECT_TRUE(topology.closed()) << topology.Describe();
    EXPECT_GT(geometry::SignedVolume(*loaded), 0.0);
    // Loading welds nothing the generator did not: same vertices, same triangles.
    EXPECT_EQ(loaded->vertices_m.size(), m.mesh_mm.vertices_m.size());
    EXPECT_EQ(loaded->triangles.size(), m.mesh_mm.triangles.size());
    EXPECT_NEAR(geometry::SignedVolume(*loaded), geometry::SignedVolume(m.mesh_mm) * 1e-9, 1e-12);
  }
}

// ---- The assemblies ----

std::shared_ptr<PhysicsAssemblyModel> Load(const std::string& name) {
  auto model = scene::LoadAssemblyFolder((kCatalog / name).string(),
                                         std::make_shared<geometry::PointColliderCache>());
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  return model.ok() ? *model : nullptr;
}

bool IsTool(const PhysicsAssemblyModel& m, int instance) {
  return m.classes[m.instances[instance].part_class].spec.tool();
}

int InstanceIndex(const PhysicsAssemblyModel& m, const std::string& name) {
  for (size_t i = 0; i < m.instances.size(); ++i)
    if (m.instances[i].name == name) return static_cast<int>(i);
  ADD_FAILURE() << "no instance " << name;
  return 0;
}

TriangleMesh Placed(const PhysicsAssemblyModel& m, int instance, const Eigen::Isometry3d& T) {
  return geometry::TransformMesh(m.classes[m.instances[instance].part_class].mesh,
                                 Eigen::Affine3d(T.matrix()));
}

Eigen::AlignedBox3d Box(const TriangleMesh& mesh) {
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices_m) box.extend(v);
  return box;
}

// Points covering a part's surface: its vertices, its triangles' centroids
// and the accurate collider's Poisson-disk samples (about 4 mm apart).
std::vector<Eigen::Vector3d> SurfaceSamples(const PhysicsAssemblyModel& m, int instance,
                                            const Eigen::Isometry3d& T) {
  const auto& pc = m.classes[m.instances[instance].part_class];
  std::vector<Eigen::Vector3d> out;
  for (const auto& v : pc.mesh.vertices_m) out.push_back(T * v);
  for (const auto& t : pc.mesh.triangles)
    out.push_back(
        T *
        ((pc.mesh.vertices_m[t[0]] + pc.mesh.vertices_m[t[1]] + pc.mesh.vertices_m[t[2]]) / 3.0));
  for (const auto& p : pc.accurate->surface_points_m) out.push_back(T * p);
  return out;
}

// World poses with every mate made: the first mate's part_a stays at its
// initial pose and the rest follow the liaison tree (B = A · b_in_a). Tools
// stay where they are.
std::vector<Eigen::Isometry3d> AssembledPoses(const PhysicsAssemblyModel& m) {
  std::vector<Eigen::Isometry3d> T(m.instances.size());
  std::vector<bool> known(m.instances.size(), false);
  for (size_t i = 0; i < m.instances.size(); ++i) {
    T[i] = m.instances[i].T_world_initial;
    known[i] = IsTool(m, static_cast<int>(i));
  }
  known[InstanceIndex(m, m.spec.mates(0).part_a())] = true;
  for (bool changed = true; changed;) {
    changed = false;
    for (const auto& mate : m.spec.mates()) {
      const int a = InstanceIndex(m, mate.part_a()), b = InstanceIndex(m, mate.part_b());
      const Eigen::Isometry3d b_in_a = core::ToEigen(mate.b_in_a());
      if (known[a] && !known[b]) {
        T[b] = T[a] * b_in_a;
        known[b] = changed = true;
      } else if (known[b] && !known[a]) {
        T[a] = T[b] * b_in_a.inverse();
        known[a] = changed = true;
      }
    }
  }
  for (size_t i = 0; i < known.size(); ++i)
    EXPECT_TRUE(known[i]) << m.instances[i].name << " is not reached by any mate";
  return T;
}

// How deep the points go into the closed mesh: the largest distance to its
// surface of a point inside it (0 when none is).
double PenetrationDepth(const std::vector<Eigen::Vector3d>& points, const TriangleMesh& solid) {
  double depth = 0.0;
  const Eigen::AlignedBox3d box = Box(solid);
  for (const auto& p : points) {
    if (!box.contains(p) || WindingNumber(p, solid) < 0.5) continue;
    depth = std::max(depth, DistanceToMesh(p, solid));
  }
  return depth;
}

double ClosestDistance(const std::vector<Eigen::Vector3d>& points, const TriangleMesh& mesh) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : points) best = std::min(best, DistanceToMesh(p, mesh));
  return best;
}

class Assembly : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    model_ = Load(GetParam());
    ASSERT_NE(model_, nullptr);
  }
  const PhysicsAssemblyModel& m() const { return *model_; }

  std::shared_ptr<PhysicsAssemblyModel> model_;
};

TEST_P(Assembly, SpecIsComplete) {
  const auto& spec = m().spec;
  EXPECT_EQ(spec.name(), GetParam());
  // Colours: distinct, so that a viewer can tell the classes apart.
  std::set<std::tuple<uint32_t, uint32_t, uint32_t>> colours;
  for (const auto& c : spec.classes()) {
    colours.insert({c.color().r(), c.color().g(), c.color().b()});
    EXPECT_TRUE(c.has_assembly_centre()) << c.name();
    EXPECT_EQ(c.tool(), c.has_tool_tip()) << c.name();
  }
  EXPECT_EQ(colours.size(), static_cast<size_t>(spec.classes_size()));
  EXPECT_GE(colours.size(), 3u);

  // The mates are a tree over the parts (every non-tool instance), tools in none.
  int parts = 0;
  for (size_t i = 0; i < m().instances.size(); ++i) parts += !IsTool(m(), static_cast<int>(i));
  EXPECT_EQ(spec.mates_size(), parts - 1);
  std::set<std::string> mate_names;
  std::set<std::set<std::string>> pairs;
  for (const auto& mate : spec.mates()) {
    SCOPED_TRACE(mate.name());
    mate_names.insert(mate.name());
    pairs.insert({mate.part_a(), mate.part_b()});
    EXPECT_FALSE(IsTool(m(), InstanceIndex(m(), mate.part_a())));
    EXPECT_FALSE(IsTool(m(), InstanceIndex(m(), mate.part_b())));
    const auto& b_class = m().classes[m().instances[InstanceIndex(m(), mate.part_b())].part_class];
    // A threaded mate's part_b is the bolt; only bolts are threaded.
    EXPECT_EQ(mate.kind() == democap::v1::MateSpec::KIND_THREADED, b_class.spec.has_thread());
    EXPECT_EQ(mate.theta1_deg(), 0.0);  // the defaults: nothing here needs others
    EXPECT_EQ(mate.theta2_deg(), 0.0);
    EXPECT_EQ(mate.radius_m(), 0.0);
  }
  EXPECT_EQ(mate_names.size(), static_cast<size_t>(spec.mates_size()));
  EXPECT_EQ(pairs.size(), static_cast<size_t>(spec.mates_size()));
  AssembledPoses(m());  // connected: every part reached

  for (const auto& p : spec.precedence()) {
    EXPECT_TRUE(mate_names.count(p.mate())) << p.mate();
    EXPECT_GT(p.after_size(), 0);
    for (const auto& a : p.after()) EXPECT_TRUE(mate_names.count(a)) << a;
  }
  EXPECT_GT(spec.precedence_size(), 0);

  // One tutorial per mate pair, a video reference.
  std::set<std::set<std::string>> tutorial_pairs;
  for (const auto& t : spec.tutorials()) {
    tutorial_pairs.insert({t.part_a(), t.part_b()});
    EXPECT_EQ(t.media().rfind("tutorials/" + spec.name() + "_", 0), 0u) << t.media();
    EXPECT_TRUE(t.media().ends_with(".mp4")) << t.media();
  }
  EXPECT_EQ(spec.tutorials_size(), spec.mates_size());
  EXPECT_EQ(tutorial_pairs, pairs);
}

TEST_P(Assembly, KitRestsOnTheTableApartAndWithinReach) {
  std::vector<Eigen::AlignedBox3d> boxes;
  for (size_t i = 0; i < m().instances.size(); ++i) {
    SCOPED_TRACE(m().instances[i].name);
    const Eigen::AlignedBox3d box =
        Box(Placed(m(), static_cast<int>(i), m().instances[i].T_world_initial));
    EXPECT_GE(box.min().y(), -1e-6);
    EXPECT_LE(box.min().y(), 0.001);
    EXPECT_GE(box.min().x(), -0.25);
    EXPECT_LE(box.max().x(), 0.25);
    EXPECT_GE(box.min().z(), -0.15);
    EXPECT_LE(box.max().z(), 0.15);
    boxes.push_back(box);
  }
  for (size_t i = 0; i < boxes.size(); ++i) {
    for (size_t j = i + 1; j < boxes.size(); ++j) {
      const double gap_x = std::max(boxes[i].min().x() - boxes[j].max().x(),
                                    boxes[j].min().x() - boxes[i].max().x());
      const double gap_z = std::max(boxes[i].min().z() - boxes[j].max().z(),
                                    boxes[j].min().z() - boxes[i].max().z());
      EXPECT_GE(std::max(gap_x, gap_z), kMinGapM - 1e-9)
          << m().instances[i].name << " and " << m().instances[j].name;
    }
  }
}

TEST_P(Assembly, AssembledPartsTouchAndDoNotInterpenetrate) {
  const auto T = AssembledPoses(m());
  const int n = static_cast<int>(m().instances.size());
  std::vector<TriangleMesh> meshes;
  std::vector<std::vector<Eigen::Vector3d>> samples;
  for (int i = 0; i < n; ++i) {
    meshes.push_back(Placed(m(), i, T[i]));
    samples.push_back(SurfaceSamples(m(), i, T[i]));
  }
  // Every pair of parts, mated or not (the bolt passes through the body upper).
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (IsTool(m(), i) || IsTool(m(), j)) continue;
      Eigen::AlignedBox3d near = Box(meshes[i]);
      near.extend(near.min() - Eigen::Vector3d::Constant(kTouchM));
      near.extend(near.max() + Eigen::Vector3d::Constant(kTouchM));
      if (!near.intersects(Box(meshes[j]))) continue;
      SCOPED_TRACE(m().instances[i].name + " and " + m().instances[j].name);
      EXPECT_LE(PenetrationDepth(samples[j], meshes[i]), kMaxPenetrationM);
      EXPECT_LE(PenetrationDepth(samples[i], meshes[j]), kMaxPenetrationM);
    }
  }
  for (const auto& mate : m().spec.mates()) {
    SCOPED_TRACE(mate.name());
    const int a = InstanceIndex(m(), mate.part_a()), b = InstanceIndex(m(), mate.part_b());
    EXPECT_LT(ClosestDistance(samples[b], meshes[a]), kTouchM);
  }
}

TEST_P(Assembly, ThreadedPartsGoIntoTheirHoles) {
  int threaded = 0;
  for (const auto& mate : m().spec.mates()) {
    if (mate.kind() != democap::v1::MateSpec::KIND_THREADED) continue;
    ++threaded;
    SCOPED_TRACE(mate.name());
    const int a = InstanceIndex(m(), mate.part_a()), b = InstanceIndex(m(), mate.part_b());
    const auto& bolt = m().classes[m().instances[b].part_class];
    const auto& target = m().classes[m().instances[a].part_class].mesh;
    const double tl = bolt.spec.thread().length_m();
    EXPECT_DOUBLE_EQ(bolt.spec.thread().pitch_m(), 0.0007);  // M4 coarse (ISO 261)
    // The bolt's axis is its y axis; the tip its lowest point along it.
    double tip_y = 0.0;
    for (const auto& v : bolt.mesh.vertices_m) tip_y = std::min(tip_y, v.y());
    EXPECT_GT(-tip_y, tl) << "shank shorter than the thread";
    const Eigen::Isometry3d b_in_a = core::ToEigen(mate.b_in_a());
    const Eigen::Vector3d axis = b_in_a.linear() * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d tip = b_in_a * Eigen::Vector3d(0, tip_y, 0);
    // In A's frame: material just beyond the tip (a blind hole's floor), the
    // hole along the threaded length, inside A's outline.
    EXPECT_GT(WindingNumber(tip - 0.001 * axis, target), 0.5);
    for (double f : {0.1, 0.5, 0.9}) {
      const Eigen::Vector3d p = tip + f * tl * axis;
      EXPECT_LT(WindingNumber(p, target), 0.5) << f;
      EXPECT_TRUE(Box(target).contains(p)) << f;
    }
  }
  EXPECT_EQ(threaded, std::string(GetParam()) == "airplane" ? 1 : 3);
}

TEST_P(Assembly, MassesAreThoseOfSmallPlasticPartsAndSteelFasteners) {
  const std::set<std::string> large = {"body_lower",  "body_upper",   "wing_top", "cockpit",
                                       "screwdriver", "shell_bottom", "shell_top"};
  for (const auto& pc : m().classes) {
    SCOPED_TRACE(pc.spec.name());
    const double g = pc.mass.mass_kg * 1000;
    EXPECT_EQ(pc.mass.source, geometry::MassSource::kClosedMesh);
    if (pc.spec.has_thread()) {
      EXPECT_EQ(pc.spec.density_kg_m3(), 7850);  // steel
      EXPECT_GE(g, 1.0);
      EXPECT_LE(g, 10.0);
    } else {
      EXPECT_EQ(pc.spec.density_kg_m3(), 1100);  // ABS
      EXPECT_GE(g, large.count(pc.spec.name()) ? 5.0 : 1.0);
      EXPECT_LE(g, 100.0);
    }
  }
}

// Thicker than two sphere radii everywhere: every sphere of both collider
// levels is its radius inside the surface, to 10 µm (the clearance correction
// stops 3 µm short on the lock's 2 mm band; a part 3.98 mm thin would fail).
TEST_P(Assembly, CollidersFitInsideEveryPart) {
  for (const auto& pc : m().classes) {
    SCOPED_TRACE(pc.spec.name());
    for (const geometry::PointCollider* c : {pc.accurate, pc.fast}) {
      EXPECT_TRUE(c->closed_mesh);
      EXPECT_GE(c->min_clearance_m, c->radius_m - 1e-5);
    }
  }
}

TEST_P(Assembly, ToolTipsAndAssemblyCentresAreOnTheirParts) {
  for (const auto& pc : m().classes) {
    SCOPED_TRACE(pc.spec.name());
    Eigen::AlignedBox3d box = Box(pc.mesh);
    box.extend(box.min() - Eigen::Vector3d::Constant(1e-9));
    box.extend(box.max() + Eigen::Vector3d::Constant(1e-9));
    EXPECT_TRUE(box.contains(core::ToEigen(pc.spec.assembly_centre()).translation()));
    if (!pc.spec.tool()) continue;
    // The tip is the shaft's end: on the axis, the part's lowest point along y.
    const Eigen::Vector3d tip = core::ToEigen(pc.spec.tool_tip()).translation();
    EXPECT_NEAR(tip.y(), box.min().y(), 1e-6);
    EXPECT_EQ(tip.x(), 0.0);
    EXPECT_EQ(tip.z(), 0.0);
    EXPECT_LT(DistanceToMesh(tip, pc.mesh), 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Catalog, Assembly, ::testing::Values("airplane", "cassette"),
                         [](const auto& param_info) { return std::string(param_info.param); });

// What the server loads by default (--catalog server/catalog): both demo
// assemblies beside the cube and hands-only.
TEST(Catalog, ServerCatalogOffersTheDemoAssemblies) {
  auto catalog = scene::LoadCatalog(kCatalog.string());
  ASSERT_TRUE(catalog.ok()) << catalog.status().ToString();
  std::set<std::string> names;
  for (const auto& model : (*catalog)->All()) names.insert(model->name);
  EXPECT_TRUE(names.count("airplane"));
  EXPECT_TRUE(names.count("cassette"));
  EXPECT_TRUE(names.count("cube"));
}

// ---- Facts of one assembly ----

TEST(Airplane, BoltHeadSeatsOnTheBodyUpperAndGoesInAfterTheHalvesAreJoined) {
  auto model = Load("airplane");
  ASSERT_NE(model, nullptr);
  const auto T = AssembledPoses(*model);
  const int bolt = InstanceIndex(*model, "bolt"), upper = InstanceIndex(*model, "body_upper");
  // The head's underside (y = 0 in the bolt's frame) is on the counterbore
  // floor, the annulus between the Ø4.5 clearance hole and the Ø9 counterbore.
  const Eigen::Vector3d seat = T[bolt] * Eigen::Vector3d(0.003, 0, 0);
  EXPECT_LT(DistanceToMesh(seat, Placed(*model, upper, T[upper])), 1e-6);
  ASSERT_EQ(model->spec.precedence_size(), 1);
  EXPECT_EQ(model->spec.precedence(0).mate(), "bolt");
  EXPECT_EQ(std::vector<std::string>(model->spec.precedence(0).after().begin(),
                                     model->spec.precedence(0).after().end()),
            std::vector<std::string>{"bu_bl"});
  // The tree of Fig. 8.
  std::vector<std::string> names;
  for (const auto& mate : model->spec.mates()) names.push_back(mate.name());
  EXPECT_EQ(names, (std::vector<std::string>{"bu_bl", "wt_bu", "c_wt", "bolt"}));
}

TEST(Cassette, ThreeInstancesOfOneScrewClassAndTheLockReleaseLast) {
  auto model = Load("cassette");
  ASSERT_NE(model, nullptr);
  int screws = 0;
  for (const auto& in : model->spec.instances()) screws += in.part_class() == "screw";
  EXPECT_EQ(screws, 3);
  std::map<std::string, std::set<std::string>> after;
  for (const auto& p : model->spec.precedence())
    after[p.mate()].insert(p.after().begin(), p.after().end());
  EXPECT_EQ(after["release"], (std::set<std::string>{"lock_l", "lock_r"}));
  for (const char* s : {"screw_1", "screw_2", "screw_3"})
    EXPECT_EQ(after[s], std::set<std::string>{"top_bottom"}) << s;
}

}  // namespace
}  // namespace democap::catalog
