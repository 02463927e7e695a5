// Point collider costs (docs/point-collider.md records the figures). The
// budget from the issue: 1000 spheres on a 10,000-triangle mesh within 50 ms.
#include <benchmark/benchmark.h>

#include "server/geometry/mass_properties.h"
#include "server/geometry/point_collider.h"
#include "server/geometry/point_collider_cache.h"

namespace democap::geometry {
namespace {

// 100 × 50 segments: exactly 10,000 triangles; 60 mm across.
const TriangleMesh& Torus() {
  static const TriangleMesh torus = MakeTorus(0.03, 0.01, 100, 50);
  return torus;
}

const TriangleMesh& Cube() {
  static const TriangleMesh cube = MakeBox({0.02, 0.02, 0.02});
  return cube;
}

void BM_BuildPointCollider(benchmark::State& state, const TriangleMesh& mesh) {
  const PointColliderOptions options{.count = static_cast<int>(state.range(0))};
  for (auto _ : state) {
    Result<PointCollider> c = BuildPointCollider(mesh, options);
    if (!c.ok()) state.SkipWithError(c.status().message().c_str());
    benchmark::DoNotOptimize(c);
  }
  state.counters["triangles"] = static_cast<double>(mesh.triangles.size());
  state.counters["spheres"] = static_cast<double>(options.count);
}
BENCHMARK_CAPTURE(BM_BuildPointCollider, torus_10k_triangles, Torus())
    ->Arg(kAccuratePointCount)
    ->Arg(kFastPointCount)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BuildPointCollider, cube_12_triangles, Cube())
    ->Arg(kAccuratePointCount)
    ->Arg(kFastPointCount)
    ->Unit(benchmark::kMillisecond);

void BM_MakeCompoundShape(benchmark::State& state) {
  const Result<PointCollider> c =
      BuildPointCollider(Torus(), {.count = static_cast<int>(state.range(0))});
  for (auto _ : state) {
    std::unique_ptr<PointColliderShape> shape = MakeCompoundShape(*c);
    benchmark::DoNotOptimize(shape);
  }
}
BENCHMARK(BM_MakeCompoundShape)
    ->Arg(kAccuratePointCount)
    ->Arg(kFastPointCount)
    ->Unit(benchmark::kMicrosecond);

void BM_CacheHit(benchmark::State& state) {
  PointColliderCache cache;
  (void)cache.Get(Torus(), {});
  for (auto _ : state) {
    Result<const PointCollider*> c = cache.Get(Torus(), {});  // hashes the mesh each time
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_CacheHit)->Unit(benchmark::kMicrosecond);

void BM_MassProperties(benchmark::State& state) {
  for (auto _ : state) {
    Result<MassProperties> p = ComputeMassProperties(Torus(), Density{1000.0});
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_MassProperties)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace democap::geometry

BENCHMARK_MAIN();
