#include "server/analysis/segmentation.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace democap::analysis {
namespace {

// The sample nearest to time t (times increasing).
size_t IndexAt(const Trajectory& tr, double t) {
  auto it = std::lower_bound(tr.begin(), tr.end(), t,
                             [](const TimedPose& p, double v) { return p.t_s < v; });
  if (it == tr.end()) return tr.size() - 1;
  size_t i = static_cast<size_t>(it - tr.begin());
  if (i > 0 && t - tr[i - 1].t_s < tr[i].t_s - t) --i;
  return i;
}

double Dist(const Trajectory& tr, size_t i, size_t j) {
  return (tr[i].T.translation() - tr[j].T.translation()).norm();
}

// Walks from `from` towards `limit` while the distance to sample `centre` stays
// below r; returns the first sample at or beyond r, or `limit`.
size_t Walk(const Trajectory& tr, size_t centre, size_t from, size_t limit, double r) {
  size_t i = from;
  while (i != limit) {
    i = limit > i ? i + 1 : i - 1;
    if (Dist(tr, centre, i) >= r) return i;
  }
  return limit;
}

}  // namespace

std::string_view StepName(Step step) {
  switch (step) {
    case Step::kApproachA:
      return "approach A";
    case Step::kGraspA:
      return "grasp A";
    case Step::kDepartA:
      return "depart A";
    case Step::kApproachAToB:
      return "approach A to B";
    case Step::kAssemble:
      return "assemble";
    case Step::kDepartAssembly:
      return "depart assembly";
  }
  return "?";
}

bool IsFine(Step step) { return step != Step::kApproachA && step != Step::kApproachAToB; }

Result<std::vector<Segment>> SegmentOperation(const SegmentationInput& in,
                                              const SegmentationSettings& settings) {
  const Trajectory& g = in.gripper;
  const Trajectory& m = in.gripper_in_mate;
  if (g.empty()) return InvalidArgument("segmentation: empty trajectory");
  if (m.size() != g.size()) {
    return InvalidArgument("segmentation: gripper has " + std::to_string(g.size()) +
                           " samples, gripper_in_mate " + std::to_string(m.size()));
  }
  for (size_t k = 0; k < g.size(); ++k) {
    if (g[k].t_s != m[k].t_s || (k > 0 && !(g[k].t_s > g[k - 1].t_s))) {
      return InvalidArgument("segmentation: sample " + std::to_string(k) +
                             " times differ or do not increase");
    }
  }
  if (!(in.grasp_t_s <= in.assembled_t_s && in.assembled_t_s <= in.release_t_s)) {
    return InvalidArgument("segmentation: grasp, assembled and release times are not in order");
  }
  if (in.grasp_t_s < g.front().t_s || in.release_t_s > g.back().t_s) {
    return InvalidArgument("segmentation: event times lie outside the trajectory");
  }
  if (!(settings.grasp_radius_m > 0 && settings.mate_radius_m > 0)) {
    return InvalidArgument("segmentation: fine-motion radii must be positive");
  }
  const size_t last = g.size() - 1;
  const size_t grasp = IndexAt(g, in.grasp_t_s);
  const size_t assembled = std::max(grasp, IndexAt(g, in.assembled_t_s));
  const size_t release = std::max(assembled, IndexAt(g, in.release_t_s));

  const size_t approach_a = Walk(g, grasp, grasp, 0, settings.grasp_radius_m);
  const size_t depart_a = Walk(g, grasp, grasp, assembled, settings.grasp_radius_m);
  const size_t approach_b = Walk(m, assembled, assembled, depart_a, settings.mate_radius_m);
  const size_t depart_b = Walk(m, release, release, last, settings.mate_radius_m);

  const size_t bounds[7] = {0, approach_a, grasp, depart_a, approach_b, release, depart_b};
  const Step steps[6] = {Step::kApproachA,    Step::kGraspA,   Step::kDepartA,
                         Step::kApproachAToB, Step::kAssemble, Step::kDepartAssembly};
  std::vector<Segment> out;
  for (int k = 0; k < 6; ++k) {
    Segment s{steps[k], bounds[k], bounds[k + 1], g[bounds[k]].t_s, g[bounds[k + 1]].t_s};
    out.push_back(s);
  }
  return out;
}

}  // namespace democap::analysis
