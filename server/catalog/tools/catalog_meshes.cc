#include "server/catalog/tools/catalog_meshes.h"

#include <cstdio>
#include <fstream>
#include <numbers>

#include "server/catalog/tools/solids.h"

namespace democap::catalog {
namespace {

// ---- Toy airplane (capture framework §II-B/C/F, Fig. 3 and 16) ----
// Part frames: x towards the nose, y up, z to the side; millimetres. The
// fuselage is 120 long, 40 wide and split at mid-height into two 20 mm halves.

// Planform of both fuselage halves: tail 16 wide at x = −60 widening to 40
// at x = −20, straight to x = 35, nose tapering to 20 wide at x = 60.
std::vector<PlanPoint> Fuselage() {
  return {{60, -10}, {60, 10}, {35, 20}, {-20, 20}, {-60, 8}, {-60, -8}, {-20, -20}, {35, -20}};
}
constexpr double kHalfHeight = 10.0;  // each half is 20 mm high, frame at its mid-height
// The bolt goes in vertically behind the wing, clear of wing and fin.
constexpr PlanPoint kBoltAxis{-35, 0};
// M4-like bolt: shank Ø4 × 20, head Ø8 × 5 (frame at the head's underside).
constexpr double kShankRadius = 2.0;
constexpr double kShankLength = 20.0;
constexpr double kHeadRadius = 4.0;
constexpr double kHeadHeight = 5.0;
// Body upper: counterbore Ø9 × 8 for the head (0.5 mm around it), then a
// Ø4.5 clearance hole (ISO 273 medium) through the 12 mm left below it.
constexpr double kCounterboreRadius = 4.5;
constexpr double kCounterboreDepth = 8.0;
constexpr double kClearanceRadius = 2.25;
// Body lower: the tapped hole, Ø4 (the thread's nominal diameter, face to
// face with the shank) and as deep as the thread length TL = 8 mm, so the
// bolt bottoms out as its advance reaches TL: 20 = 12 in the upper + 8.
constexpr double kTappedDepth = 8.0;

geometry::TriangleMesh BodyLower() {
  SolidBuilder b;
  AddPlate(&b, {{Fuselage(), Hole{kBoltAxis, {{kShankRadius, kTappedDepth}}, false}}}, -kHalfHeight,
           kHalfHeight);
  return b.Finish("body_lower");
}

geometry::TriangleMesh BodyUpper() {
  SolidBuilder b;
  AddPlate(&b,
           {{Fuselage(),
             Hole{kBoltAxis,
                  {{kCounterboreRadius, kCounterboreDepth}, {kClearanceRadius, 2 * kHalfHeight}},
                  true}}},
           -kHalfHeight, kHalfHeight);
  // Tail fin, 6 thick, 18 high, 16 long at the root (straight for 4 mm) and
  // tapering to 8: a second shell standing on the top face, flush with the tail.
  AddRectStack(&b, {{{-60, -44, -3, 3}, kHalfHeight},
                    {{-60, -44, -3, 3}, kHalfHeight + 4},
                    {{-60, -52, -3, 3}, kHalfHeight + 18}});
  return b.Finish("body_upper");
}

geometry::TriangleMesh WingTop() {
  // 160 span, 6 thick; chord 44 at the root, 28 at the tips; leading edge
  // swept back 12, trailing edge forward 4.
  SolidBuilder b;
  AddPlate(&b, {{{{10, -80}, {22, 0}, {10, 80}, {-18, 80}, {-22, 0}, {-18, -80}}, std::nullopt}},
           -3, 3);
  return b.Finish("wing_top");
}

geometry::TriangleMesh Cockpit() {
  // Canopy block: 40 × 24 footprint, 16 high: straight sides for 4 mm, then
  // tapering to a 20 × 16 top set back.
  SolidBuilder b;
  AddRectStack(&b, {{{-20, 20, -12, 12}, -8}, {{-20, 20, -12, 12}, -4}, {{-14, 6, -8, 8}, 8}});
  return b.Finish("cockpit");
}

geometry::TriangleMesh Bolt() {
  SolidBuilder b;
  AddLathe(&b,
           {{0, -kShankLength},
            {kShankRadius, -kShankLength},
            {kShankRadius, 0},
            {kHeadRadius, 0},
            {kHeadRadius, kHeadHeight},
            {0, kHeadHeight}},
           kRoundSegments, 0.0);
  return b.Finish("bolt");
}

geometry::TriangleMesh Screwdriver() {
  // Hexagonal throughout so that it lies on a flat: shaft 5 across flats ×
  // 50, handle 20 across flats × 70 with a tapered ferrule and end. Frame at
  // the middle of its 120 length; the tip is at y = −60.
  SolidBuilder b;
  AddLathe(&b, {{0, -60}, {2.5, -60}, {2.5, -10}, {6, -10}, {10, -2}, {10, 56}, {8, 60}, {0, 60}},
           6, std::numbers::pi / 6);
  return b.Finish("screwdriver");
}

// ---- Cassette (workcell paper Fig. 1 and 3: shells, three identical screws,
// the tape lock: two locks and the lock release) ----
// Frames: x along the 100 mm length, y up, z across the 64 mm depth.

// Screw axes (screw_1, screw_2, screw_3) in the bottom shell's frame; the top shell is centred 8 mm
// behind it (it leaves the front 16 mm strip open for the lock), so its holes
// are at z + 8.
constexpr PlanPoint kScrewAxes[3] = {{-40, -24}, {0, 6}, {40, -24}};  // in strip order
constexpr double kTopShellOffsetZ = 8.0;
// Three 30 mm strips, one hole each (the plate triangulates one hole per cell).
constexpr double kStripX[4] = {-50, -20, 20, 50};

std::vector<PlateCell> Strips(double z_min, double z_max, double z_shift, const Hole& pattern) {
  std::vector<PlateCell> cells;
  for (int i = 0; i < 3; ++i) {
    Hole hole = pattern;
    hole.centre = {kScrewAxes[i].x, kScrewAxes[i].z + z_shift};
    cells.push_back({{{kStripX[i], z_min},
                      {kStripX[i + 1], z_min},
                      {kStripX[i + 1], z_max},
                      {kStripX[i], z_max}},
                     hole});
  }
  return cells;
}

geometry::TriangleMesh ShellBottom() {
  // 100 × 64 × 7. Tapped holes Ø4 × 3 (TL): the 4 mm floor left below them is
  // two collider sphere radii.
  SolidBuilder b;
  AddPlate(&b, Strips(-32, 32, 0, Hole{{}, {{2.0, 3.0}}, false}), -3.5, 3.5);
  return b.Finish("shell_bottom");
}

geometry::TriangleMesh ShellTop() {
  // 100 × 48 × 5 with Ø4.5 clearance holes through.
  SolidBuilder b;
  AddPlate(&b, Strips(-24, 24, kTopShellOffsetZ, Hole{{}, {{2.25, 5.0}}, true}), -2.5, 2.5);
  return b.Finish("shell_top");
}

geometry::TriangleMesh Screw() {
  // Pan head Ø8 × 4.5 with a 1 mm chamfer, shank Ø4 × 8 (5 through the top
  // shell, 3 into the bottom); frame at the head's underside.
  SolidBuilder b;
  AddLathe(&b, {{0, -8}, {2, -8}, {2, 0}, {4, 0}, {4, 3.5}, {3, 4.5}, {0, 4.5}}, kRoundSegments,
           0.0);
  return b.Finish("screw");
}

geometry::TriangleMesh Lock() {
  // 16 × 8 × 12 block whose +x face is straight for 2 mm and then leans in
  // by 4 over the remaining 6: the face the lock release bears on.
  SolidBuilder b;
  AddRectStack(&b, {{{-8, 8, -6, 6}, -4}, {{-8, 8, -6, 6}, -2}, {{-8, 4, -6, 6}, 4}});
  return b.Finish("lock");
}

geometry::TriangleMesh LockRelease() {
  // Wedge 12 deep and 12 high: 14 wide for its first 2 mm, widening to 22 over
  // the next 6 at the locks' slope (2 in 3), then straight for 4 (a face at
  // least two sphere radii tall). Pushed down between the two locks it bears
  // on both leaning faces at once.
  SolidBuilder b;
  AddRectStack(
      &b,
      {{{-7, 7, -6, 6}, -6}, {{-7, 7, -6, 6}, -4}, {{-11, 11, -6, 6}, 2}, {{-11, 11, -6, 6}, 6}});
  return b.Finish("lock_release");
}

}  // namespace

std::vector<CatalogMesh> CatalogMeshes() {
  return {
      {"airplane/body_lower.obj", "toy airplane: lower fuselage half, tapped hole for the bolt",
       BodyLower()},
      {"airplane/body_upper.obj",
       "toy airplane: upper fuselage half with tail fin, counterbored hole for the bolt",
       BodyUpper()},
      {"airplane/wing_top.obj", "toy airplane: wing, on top of the upper fuselage", WingTop()},
      {"airplane/cockpit.obj", "toy airplane: cockpit canopy, on top of the wing", Cockpit()},
      {"airplane/bolt.obj", "toy airplane: M4-like bolt, head 8 x 5, shank 4 x 20", Bolt()},
      {"airplane/screwdriver.obj", "toy airplane: screwdriver (tool), hexagonal, 120 long",
       Screwdriver()},
      {"cassette/screwdriver.obj",
       "cassette: the airplane's screwdriver (tool), hexagonal, 120 long", Screwdriver()},
      {"cassette/shell_bottom.obj", "cassette: bottom shell with three tapped holes",
       ShellBottom()},
      {"cassette/shell_top.obj", "cassette: top shell with three clearance holes", ShellTop()},
      {"cassette/screw.obj", "cassette: pan-head screw, head 8 x 4.5, shank 4 x 8", Screw()},
      {"cassette/lock.obj", "cassette: tape lock (forward and reverse are one class)", Lock()},
      {"cassette/lock_release.obj", "cassette: lock release wedge", LockRelease()},
  };
}

std::string ToObj(const CatalogMesh& m) {
  std::string s =
      "# democap catalog: " + m.path + "\n# " + m.comment +
      "\n# Generated by democap-make-catalog (server/catalog/tools); do not edit.\n"
      "# Millimetres (scale_to_m: 0.001), closed, counter-clockwise seen from outside.\n";
  char line[128];
  for (const auto& v : m.mesh_mm.vertices_m) {
    std::snprintf(line, sizeof line, "v %.4f %.4f %.4f\n", v.x(), v.y(), v.z());
    s += line;
  }
  for (const auto& t : m.mesh_mm.triangles) {
    std::snprintf(line, sizeof line, "f %d %d %d\n", t[0] + 1, t[1] + 1, t[2] + 1);
    s += line;
  }
  return s;
}

Status WriteCatalogMeshes(const std::filesystem::path& catalog_dir) {
  for (const auto& m : CatalogMeshes()) {
    const std::filesystem::path path = catalog_dir / m.path;
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) return IoError(path.parent_path().string() + ": " + ec.message());
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << ToObj(m);
    out.close();
    if (!out) return IoError(path.string() + ": cannot be written");
  }
  return Status::Ok();
}

}  // namespace democap::catalog
