#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "server/geometry/sample_elimination_internal.h"

namespace democap::geometry::internal {
namespace {

// Max-heap of point indices by weight with decrease-key; ties pop the larger
// index first.
class EliminationHeap {
 public:
  explicit EliminationHeap(const std::vector<double>& weight) : weight_(weight) {
    const int n = static_cast<int>(weight.size());
    heap_.resize(n);
    position_.resize(n);
    for (int i = 0; i < n; ++i) heap_[i] = position_[i] = i;
    for (int i = n / 2 - 1; i >= 0; --i) SiftDown(i);
  }
  int size() const { return static_cast<int>(heap_.size()); }
  int Top() const { return heap_[0]; }
  void Pop() {
    position_[heap_[0]] = -1;
    heap_[0] = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) {
      position_[heap_[0]] = 0;
      SiftDown(0);
    }
  }
  bool Contains(int item) const { return position_[item] >= 0; }
  // The item's weight has decreased.
  void Decreased(int item) { SiftDown(position_[item]); }

 private:
  bool Above(int a, int b) const {
    return weight_[a] > weight_[b] || (weight_[a] == weight_[b] && a > b);
  }
  void SiftDown(int i) {
    const int n = size();
    for (;;) {
      const int l = 2 * i + 1;
      const int r = l + 1;
      int top = i;
      if (l < n && Above(heap_[l], heap_[top])) top = l;
      if (r < n && Above(heap_[r], heap_[top])) top = r;
      if (top == i) return;
      std::swap(heap_[i], heap_[top]);
      position_[heap_[i]] = i;
      position_[heap_[top]] = top;
      i = top;
    }
  }

  const std::vector<double>& weight_;
  std::vector<int> heap_;
  std::vector<int> position_;  // -1 once popped
};

}  // namespace

double MaxPoissonDiskRadius(double area, int count) {
  return std::sqrt(area / (2.0 * std::sqrt(3.0) * count));
}

PointGrid::PointGrid(const std::vector<Eigen::Vector3d>& points, double cell_size) {
  if (points.empty()) return;
  Eigen::AlignedBox3d box;
  for (const auto& p : points) box.extend(p);
  // Cells larger than asked when the points span more than 2^21 cells: still
  // correct (callers check distances), only slower.
  const double extent = box.diagonal().maxCoeff();
  const double inv_cell =
      std::min(1.0 / cell_size, static_cast<double>(kMaxCell - 1) / std::max(extent, 1e-300));
  using Cell = std::array<int64_t, 3>;
  auto cell_of = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = (p - box.min()) * inv_cell;
    auto clamp = [](double v) {
      return std::clamp<int64_t>(static_cast<int64_t>(std::floor(v)), 0, kMaxCell);
    };
    return Cell{clamp(q.x()), clamp(q.y()), clamp(q.z())};
  };

  const int n = static_cast<int>(points.size());
  std::vector<std::pair<uint64_t, int>> entries;
  entries.reserve(n);
  for (int i = 0; i < n; ++i) {
    const Cell c = cell_of(points[i]);
    entries.emplace_back(Pack(c[0], c[1], c[2]), i);
  }
  std::sort(entries.begin(), entries.end());

  std::vector<uint64_t> cell_keys;  // sorted, unique
  std::vector<int> cell_start;      // first item of each cell, then n
  items_.resize(n);
  positions_.resize(n);
  cell_of_point_.resize(n);
  for (int k = 0; k < n; ++k) {
    if (k == 0 || entries[k].first != entries[k - 1].first) {
      cell_keys.push_back(entries[k].first);
      cell_start.push_back(k);
    }
    items_[k] = entries[k].second;
    positions_[k] = points[entries[k].second];
    cell_of_point_[entries[k].second] = static_cast<int>(cell_keys.size()) - 1;
  }
  cell_start.push_back(n);

  const uint64_t mask = static_cast<uint64_t>(kMaxCell);
  runs_.reserve(9 * cell_keys.size());
  for (const uint64_t key : cell_keys) {
    const int64_t x = static_cast<int64_t>(key >> (2 * kBits));
    const int64_t y = static_cast<int64_t>((key >> kBits) & mask);
    const int64_t z = static_cast<int64_t>(key & mask);
    for (int64_t dx = -1; dx <= 1; ++dx) {
      for (int64_t dy = -1; dy <= 1; ++dy) {
        const int64_t nx = x + dx;
        const int64_t ny = y + dy;
        if (nx < 0 || ny < 0 || nx > kMaxCell || ny > kMaxCell) {
          runs_.emplace_back(0, 0);
          continue;
        }
        const uint64_t first = Pack(nx, ny, std::max<int64_t>(z - 1, 0));
        const uint64_t last = Pack(nx, ny, std::min<int64_t>(z + 1, kMaxCell));
        const auto lo = std::lower_bound(cell_keys.begin(), cell_keys.end(), first);
        const auto hi = std::upper_bound(lo, cell_keys.end(), last);
        runs_.emplace_back(cell_start[lo - cell_keys.begin()], cell_start[hi - cell_keys.begin()]);
      }
    }
  }
}

std::vector<int> EliminateSamples(const std::vector<Eigen::Vector3d>& points, int target,
                                  double area) {
  const int m = static_cast<int>(points.size());
  assert(target > 0 && target <= m);
  const double d_max = 2.0 * MaxPoissonDiskRadius(area, target);
  static_assert(kEliminationGamma == 1.5 && kEliminationAlpha == 8.0,
                "the powers below are written out for these exponents");
  const double ratio = static_cast<double>(target) / m;
  const double d_min = d_max * kEliminationBeta * (1.0 - ratio * std::sqrt(ratio));
  const double d_max2 = d_max * d_max;
  const double inv_d_max = 1.0 / d_max;
  // w_ij, recomputed rather than stored when i is eliminated: the same
  // operations on the same operands, so exactly the amount added before.
  auto pair_weight = [&](const Eigen::Vector3d& pi, const Eigen::Vector3d& pj) {
    const double d2 = (pi - pj).squaredNorm();
    if (d2 >= d_max2) return 0.0;
    // x^8 by squaring: only correctly rounded operations, so the weights
    // are bit-identical on every IEEE-754 platform (std::pow is not).
    const double x = 1.0 - std::max(std::sqrt(d2), d_min) * inv_d_max;
    const double x2 = x * x;
    const double x4 = x2 * x2;
    return x4 * x4;
  };

  const PointGrid grid(points, d_max);
  std::vector<double> weight(m, 0.0);
  for (int i = 0; i < m; ++i) {
    grid.ForEachNear(i, [&](int j, const Eigen::Vector3d& pj) {
      if (j != i) weight[i] += pair_weight(points[i], pj);
    });
  }
  EliminationHeap heap(weight);
  while (heap.size() > target) {
    const int i = heap.Top();
    heap.Pop();
    grid.ForEachNear(i, [&](int j, const Eigen::Vector3d& pj) {
      if (!heap.Contains(j)) return;
      const double w = pair_weight(points[i], pj);
      if (w == 0.0) return;
      weight[j] -= w;
      heap.Decreased(j);
    });
  }
  std::vector<int> kept;
  kept.reserve(target);
  for (int i = 0; i < m; ++i) {
    if (heap.Contains(i)) kept.push_back(i);
  }
  return kept;
}

double MinPairDistance(const std::vector<Eigen::Vector3d>& points, double search_radius) {
  double best2 = std::numeric_limits<double>::infinity();
  const double r2 = search_radius * search_radius;
  const PointGrid grid(points, search_radius);
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    grid.ForEachNear(i, [&](int j, const Eigen::Vector3d& pj) {
      if (j <= i) return;
      const double d2 = (points[i] - pj).squaredNorm();
      if (d2 < r2) best2 = std::min(best2, d2);
    });
  }
  return std::sqrt(best2);
}

}  // namespace democap::geometry::internal
