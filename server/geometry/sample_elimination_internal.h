// Weighted sample elimination (C. Yuksel, "Sample Elimination for Generating
// Poisson Disk Sample Sets", Computer Graphics Forum 34(2), 2015): from M
// candidate points keep the N whose neighbourhoods are least crowded, giving a
// Poisson-disk (blue-noise) set without choosing a disk radius up front.
// Deterministic: no hashing, no threads, fixed tie-breaks.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

namespace democap::geometry::internal {

// The paper's recommended parameters, also the defaults of Yuksel's reference
// implementation (cyCodeBase, cySampleElim.h): α = 8, weight limiting with
// β = 0.65, γ = 1.5.
inline constexpr double kEliminationAlpha = 8.0;
inline constexpr double kEliminationBeta = 0.65;
inline constexpr double kEliminationGamma = 1.5;

// The largest Poisson-disk radius N disks can have on a surface of area A
// (hexagonal packing): r_max = sqrt(A / (2·sqrt(3)·N)); samples of an ideal
// set are 2·r_max apart.
double MaxPoissonDiskRadius(double area, int count);

// Uniform grid over a point set, cells of a given size. Points are stored
// sorted by packed cell key (z fastest), so the three cells along z of a
// neighbourhood are one contiguous run, and each occupied cell keeps its 9
// runs, found once: a query is then 9 loops, no search. No hash table, so the
// visiting order is fixed.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double cell_size);

  // Calls f(j, point_j) for every point j (including i) in the 27 cells
  // around point i's cell, which covers every point within cell_size of it.
  // Order: by cell, then index. Positions are read from a copy stored in
  // that order, so the scan is sequential in memory.
  template <typename F>
  void ForEachNear(int i, F&& f) const {
    const std::pair<int, int>* runs = &runs_[9 * static_cast<size_t>(cell_of_point_[i])];
    for (int k = 0; k < 9; ++k) {
      for (int t = runs[k].first; t < runs[k].second; ++t) f(items_[t], positions_[t]);
    }
  }

 private:
  static constexpr int kBits = 21;
  static constexpr int64_t kMaxCell = (int64_t{1} << kBits) - 1;
  static uint64_t Pack(int64_t x, int64_t y, int64_t z) {
    return (static_cast<uint64_t>(x) << (2 * kBits)) | (static_cast<uint64_t>(y) << kBits) |
           static_cast<uint64_t>(z);
  }

  std::vector<int> items_;                  // point indices sorted by (cell key, index)
  std::vector<Eigen::Vector3d> positions_;  // positions_[t] = points[items_[t]]
  std::vector<int> cell_of_point_;          // by point index
  std::vector<std::pair<int, int>> runs_;   // 9 per occupied cell: ranges of items_
};

// Indices (ascending) of the `target` points of `points` kept by weighted
// sample elimination with weight w_ij = (1 − max(d_ij, d_min) / d_max)^α for
// d_ij < d_max, d_max = 2·MaxPoissonDiskRadius(area, target) and d_min =
// d_max·β·(1 − (target / M)^γ) (weight limiting). Requires 0 < target <= M.
std::vector<int> EliminateSamples(const std::vector<Eigen::Vector3d>& points, int target,
                                  double area);

// Smallest distance between two of `points`, searching pairs closer than
// `search_radius`; +infinity when there are none.
double MinPairDistance(const std::vector<Eigen::Vector3d>& points, double search_radius);

}  // namespace democap::geometry::internal
