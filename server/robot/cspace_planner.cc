#include "server/robot/cspace_planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <queue>
#include <random>

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

namespace democap::robot {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Uniform sampling from our own seeded generator, so that a plan depends
// only on its options' seed (OMPL's RNG seeds itself once per process).
class SeededSampler : public ob::StateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, uint32_t seed) : ob::StateSampler(space), gen_(seed) {}
  void sampleUniform(ob::State* state) override {
    const auto& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    auto* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    for (size_t i = 0; i < b.low.size(); ++i) {
      v[i] = std::uniform_real_distribution<double>(b.low[i], b.high[i])(gen_);
    }
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    const auto& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    auto* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    const auto* n = near->as<ob::RealVectorStateSpace::StateType>()->values;
    for (size_t i = 0; i < b.low.size(); ++i) {
      v[i] =
          std::clamp(std::uniform_real_distribution<double>(n[i] - distance, n[i] + distance)(gen_),
                     b.low[i], b.high[i]);
    }
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stdDev) override {
    const auto& b = space_->as<ob::RealVectorStateSpace>()->getBounds();
    auto* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
    const auto* m = mean->as<ob::RealVectorStateSpace::StateType>()->values;
    for (size_t i = 0; i < b.low.size(); ++i) {
      v[i] = std::clamp(std::normal_distribution<double>(m[i], stdDev)(gen_), b.low[i], b.high[i]);
    }
  }

 private:
  std::mt19937 gen_;
};

// The straight joint-space edge a -> b, checked at interior states at most
// `res` apart (a and b themselves are checked by the caller) — the same
// subdivision as OMPL's DiscreteMotionValidator.
bool EdgeFree(CollisionWorld& w, const Eigen::VectorXd& a, const Eigen::VectorXd& b, double res) {
  const int n = static_cast<int>(std::ceil((b - a).norm() / res));
  // Bisection order: coarse points first, so blocked edges fail early.
  std::vector<int> order;
  std::queue<std::pair<int, int>> q;
  q.push({0, n});
  while (!q.empty()) {
    auto [lo, hi] = q.front();
    q.pop();
    if (hi - lo < 2) continue;
    const int mid = (lo + hi) / 2;
    order.push_back(mid);
    q.push({lo, mid});
    q.push({mid, hi});
  }
  for (int i : order) {
    if (!w.IsValid(a + (b - a) * (static_cast<double>(i) / n))) return false;
  }
  return true;
}

// Greedy deterministic shortcutting: from each kept vertex jump to the
// farthest later vertex reachable by a free straight edge.
std::vector<Eigen::VectorXd> Shortcut(CollisionWorld& w, std::vector<Eigen::VectorXd> path,
                                      double res) {
  std::vector<Eigen::VectorXd> out{path.front()};
  size_t i = 0;
  while (i + 1 < path.size()) {
    size_t j = path.size() - 1;
    while (j > i + 1 && !EdgeFree(w, path[i], path[j], res)) --j;
    out.push_back(path[j]);
    i = j;
  }
  return out;
}

Status CheckEnds(CollisionWorld& w, const Eigen::VectorXd& q0, const Eigen::VectorXd& q1) {
  const RobotKinematics& r = w.robot();
  if (q0.size() != r.dof() || q1.size() != r.dof()) {
    return InvalidArgument("gross motion: configurations must have " + std::to_string(r.dof()) +
                           " joint values");
  }
  for (const auto& [q, which] : {std::pair{q0, "start"}, {q1, "goal"}}) {
    for (int j = 0; j < r.dof(); ++j) {
      const JointLimit& l = r.limits()[j];
      if (q[j] < l.lower || q[j] > l.upper) {
        return InvalidArgument(std::string("gross motion: ") + which + " joint \"" + l.joint +
                               "\" = " + std::to_string(q[j]) + " rad outside its limits [" +
                               std::to_string(l.lower) + ", " + std::to_string(l.upper) + "]");
      }
    }
    const CollisionReport rep = w.Check(q);
    if (rep.in_collision()) {
      return FailedPrecondition(std::string("gross motion: ") + which +
                                " in collision: " + rep.Describe());
    }
  }
  return Status::Ok();
}

Result<std::vector<Eigen::VectorXd>> Rrt(CollisionWorld& w, const Eigen::VectorXd& q0,
                                         const Eigen::VectorXd& q1, const GrossPlanOptions& o,
                                         double budget_s) {
  const RobotKinematics& r = w.robot();
  const int n = r.dof();
  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (int j = 0; j < n; ++j) {
    bounds.setLow(j, r.limits()[j].lower);
    bounds.setHigh(j, r.limits()[j].upper);
  }
  space->setBounds(bounds);
  uint32_t k = 0;
  space->setStateSamplerAllocator([seed = o.seed, &k](const ob::StateSpace* s) {
    return std::make_shared<SeededSampler>(s, seed * 7919u + k++);
  });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  auto to_eigen = [n](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(v, n));
  };
  si->setStateValidityChecker([&](const ob::State* s) { return w.IsValid(to_eigen(s)); });
  // OMPL's resolution is a fraction of the space's extent (the diagonal of
  // the joint-limit box): edge states at most edge_resolution_rad apart.
  si->setStateValidityCheckingResolution(o.edge_resolution_rad / space->getMaximumExtent());
  si->setup();
  ob::ScopedState<> start(space), goal(space);
  for (int j = 0; j < n; ++j) {
    start[j] = q0[j];
    goal[j] = q1[j];
  }
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(start, goal);
  og::RRTConnect planner(si);
  planner.setProblemDefinition(pdef);
  planner.setup();
  const ob::PlannerStatus st = planner.solve(ob::timedPlannerTerminationCondition(budget_s));
  if (st != ob::PlannerStatus::EXACT_SOLUTION) return FailedPrecondition("");
  auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
  std::vector<Eigen::VectorXd> out;
  for (const ob::State* s : path->getStates()) out.push_back(to_eigen(s));
  out.front() = q0;
  out.back() = q1;
  return out;
}

}  // namespace

// ---- Roadmap --------------------------------------------------------------

struct CSpaceRoadmap::Impl {
  CollisionWorld* world = nullptr;
  std::vector<Eigen::VectorXd> nodes;
  std::vector<std::vector<int>> adj;
  std::map<std::pair<int, int>, bool> edge_free;  // checked edges (a < b)
  std::vector<int8_t> node_free;                  // 1 free, 0 blocked, -1 unknown
  int64_t generation = 0;                         // the world's, when the caches were filled
  int neighbours = 10;

  // The world changed (parts moved, a part picked up): forget what was
  // checked; milestones are re-checked lazily when a path uses them.
  void Refresh() {
    if (world->generation() == generation) return;
    generation = world->generation();
    edge_free.clear();
    std::fill(node_free.begin(), node_free.end(), -1);
  }

  std::vector<int> Nearest(const Eigen::VectorXd& q, int k, int skip) const {
    std::vector<std::pair<double, int>> d;
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i) {
      if (i != skip) d.push_back({(nodes[i] - q).squaredNorm(), i});
    }
    k = std::min<int>(k, d.size());
    std::partial_sort(d.begin(), d.begin() + k, d.end());
    std::vector<int> out;
    for (int i = 0; i < k; ++i) out.push_back(d[i].second);
    return out;
  }
};

CSpaceRoadmap::CSpaceRoadmap() : impl_(std::make_unique<Impl>()) {}
CSpaceRoadmap::~CSpaceRoadmap() = default;
int CSpaceRoadmap::milestones() const { return static_cast<int>(impl_->nodes.size()); }

std::unique_ptr<CSpaceRoadmap> CSpaceRoadmap::Build(CollisionWorld& world, int milestones,
                                                    int neighbours, uint32_t seed) {
  std::unique_ptr<CSpaceRoadmap> rm(new CSpaceRoadmap());
  Impl& im = *rm->impl_;
  im.world = &world;
  im.neighbours = neighbours;
  const RobotKinematics& r = world.robot();
  std::mt19937 gen(seed);
  const int64_t q0 = world.queries();
  for (int attempt = 0; attempt < milestones * 50 && static_cast<int>(im.nodes.size()) < milestones;
       ++attempt) {
    Eigen::VectorXd q(r.dof());
    for (int j = 0; j < r.dof(); ++j) {
      q[j] = std::uniform_real_distribution<double>(r.limits()[j].lower, r.limits()[j].upper)(gen);
    }
    if (world.IsValid(q)) im.nodes.push_back(q);
  }
  im.adj.resize(im.nodes.size());
  im.node_free.assign(im.nodes.size(), 1);
  im.generation = world.generation();
  for (int i = 0; i < static_cast<int>(im.nodes.size()); ++i) {
    for (int j : im.Nearest(im.nodes[i], neighbours, i)) {
      im.adj[i].push_back(j);
      im.adj[j].push_back(i);
    }
  }
  for (auto& a : im.adj) {
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }
  rm->build_checks_ = world.queries() - q0;
  return rm;
}

namespace {

// Lazy PRM query: A* over edges not known to be blocked; the edges of the
// found path are checked (and cached); repeat until a path is all free.
// Nodes n and n+1 are the query's start and goal, joined to their nearest
// milestones and to each other (their edges are not cached).
std::vector<Eigen::VectorXd> RoadmapQuery(CSpaceRoadmap::Impl& im, const Eigen::VectorXd& q0,
                                          const Eigen::VectorXd& q1, double res,
                                          Clock::time_point t0, double budget_s) {
  im.Refresh();
  const int n = static_cast<int>(im.nodes.size());
  auto node = [&](int i) -> const Eigen::VectorXd& {
    return i < n ? im.nodes[i] : (i == n ? q0 : q1);
  };
  std::vector<std::vector<int>> extra(2);
  extra[0] = im.Nearest(q0, im.neighbours, -1);
  extra[1] = im.Nearest(q1, im.neighbours, -1);
  extra[0].push_back(n + 1);
  std::map<std::pair<int, int>, bool> local;
  // The edge's cached result, if checked: start/goal edges live per query.
  auto known = [&](int a, int b) -> std::optional<bool> {
    const auto& m = (a >= n || b >= n) ? local : im.edge_free;
    auto it = m.find(std::minmax(a, b));
    if (it == m.end()) return std::nullopt;
    return it->second;
  };
  auto neighbours_of = [&](int i, std::vector<int>* out) {
    out->clear();
    if (i < n) {
      *out = im.adj[i];
      for (int e = 0; e < 2; ++e) {
        if (std::find(extra[e].begin(), extra[e].end(), i) != extra[e].end()) out->push_back(n + e);
      }
    } else {
      *out = extra[i - n];
      if (i == n + 1) out->push_back(n);
    }
  };
  std::vector<int> nb;
  while (Since(t0) < budget_s) {
    // A* from n to n+1.
    const int total = n + 2;
    std::vector<double> g(total, INFINITY);
    std::vector<int> parent(total, -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
    g[n] = 0;
    open.push({(q1 - q0).norm(), n});
    while (!open.empty()) {
      const auto [f, i] = open.top();
      open.pop();
      if (i == n + 1) break;
      if (f > g[i] + (node(i) - q1).norm() + 1e-12) continue;
      neighbours_of(i, &nb);
      for (int j : nb) {
        if (known(i, j) == false || (j < n && im.node_free[j] == 0)) continue;
        const double gj = g[i] + (node(i) - node(j)).norm();
        if (gj < g[j]) {
          g[j] = gj;
          parent[j] = i;
          open.push({gj + (node(j) - q1).norm(), j});
        }
      }
    }
    if (parent[n + 1] < 0) return {};
    std::vector<int> ids{n + 1};
    while (ids.back() != n) ids.push_back(parent[ids.back()]);
    std::reverse(ids.begin(), ids.end());
    bool all_free = true;
    for (int i : ids) {
      if (i < n && im.node_free[i] < 0) im.node_free[i] = im.world->IsValid(im.nodes[i]) ? 1 : 0;
      if (i < n && im.node_free[i] == 0) all_free = false;
    }
    for (size_t e = 0; e + 1 < ids.size() && all_free; ++e) {
      const int a = ids[e], b = ids[e + 1];
      if (known(a, b).has_value()) continue;  // known free (blocked ones are skipped by A*)
      const bool ok = EdgeFree(*im.world, node(a), node(b), res);
      ((a >= n || b >= n) ? local : im.edge_free)[std::minmax(a, b)] = ok;
      all_free = ok;
    }
    if (all_free) {
      std::vector<Eigen::VectorXd> out;
      for (int i : ids) out.push_back(node(i));
      return out;
    }
  }
  return {};
}

}  // namespace

// ---- Planning -------------------------------------------------------------

double EdgeCheckTravel(const RobotKinematics& r, double step_rad) {
  const Eigen::VectorXd q = r.home();
  const auto poses = r.LinkPoses(q);
  const int links = static_cast<int>(poses.size());
  std::vector<double> rho(links, 0), seg(links, 0);
  for (const LinkMesh& lm : r.link_meshes()) {
    for (int i = 0; i < links; ++i) {
      if (r.link_names()[i] != lm.link) continue;
      for (const Eigen::Vector3d& v : lm.mesh.vertices_m) rho[i] = std::max(rho[i], v.norm());
    }
  }
  rho[links - 1] = std::max(rho[links - 1], r.T_flange_tcp().translation().norm());
  for (int i = 1; i < links; ++i) {
    seg[i] = (poses[i].translation() - poses[i - 1].translation()).norm();
  }
  double sum2 = 0;
  for (int j = 0; j < r.dof(); ++j) {
    // The first link that joint j moves: its origin lies on the axis.
    Eigen::VectorXd qj = q;
    qj[j] += 1e-3;
    const auto moved = r.LinkPoses(qj);
    int c = links - 1;
    for (int i = 0; i < links; ++i) {
      if (!moved[i].isApprox(poses[i], 1e-12)) {
        c = i;
        break;
      }
    }
    double reach = 0, chain = 0;
    for (int i = c; i < links; ++i) {
      if (i > c) chain += seg[i];
      reach = std::max(reach, chain + rho[i]);
    }
    sum2 += reach * reach;
  }
  return step_rad * std::sqrt(sum2);
}

Result<GrossPath> PlanGrossMotion(CollisionWorld& world, const Eigen::VectorXd& q_start,
                                  const Eigen::VectorXd& q_goal, const GrossPlanOptions& o,
                                  CSpaceRoadmap* roadmap) {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  const Clock::time_point t0 = Clock::now();
  const int64_t checks0 = world.queries();
  DEMOCAP_RETURN_IF_ERROR(CheckEnds(world, q_start, q_goal));
  GrossPath out;
  std::vector<Eigen::VectorXd> path;
  if (roadmap && roadmap->impl()->world == &world) {
    path =
        RoadmapQuery(*roadmap->impl(), q_start, q_goal, o.edge_resolution_rad, t0, o.time_budget_s);
    out.from_roadmap = !path.empty();
  }
  if (path.empty()) {
    const double left = o.time_budget_s - Since(t0);
    auto rrt = left > 0 ? Rrt(world, q_start, q_goal, o, left)
                        : Result<std::vector<Eigen::VectorXd>>(FailedPrecondition(""));
    if (!rrt.ok()) {
      return FailedPrecondition("gross motion: no collision-free path found within the budget of " +
                                std::to_string(o.time_budget_s) + " s (" +
                                std::to_string(world.queries() - checks0) + " collision checks)");
    }
    path = std::move(*rrt);
  }
  out.waypoints = Shortcut(world, std::move(path), o.edge_resolution_rad);
  out.planning_time_s = Since(t0);
  out.collision_checks = world.queries() - checks0;
  // Timing: each straight piece rest to rest (the path's corners are not
  // smoothed: stopping there keeps every sample on a checked edge).
  out.samples.push_back(q_start);
  for (size_t i = 0; i + 1 < out.waypoints.size(); ++i) {
    auto piece = JointSpaceMove(world.robot(), out.waypoints[i], out.waypoints[i + 1], o.timing);
    if (!piece.ok()) return piece.status();
    out.samples.insert(out.samples.end(), piece->begin() + 1, piece->end());
  }
  return out;
}

Result<std::vector<Eigen::VectorXd>> CheckedGrossMove(
    const RobotKinematics& robot, const Eigen::VectorXd& q0, const Eigen::VectorXd& q1,
    const GrossMotionSettings& settings, CollisionWorld& world, CSpaceRoadmap* roadmap) {
  if (&world.robot() != &robot) {
    return InvalidArgument("gross motion: the collision world is built for robot \"" +
                           world.robot().name() + "\", not \"" + robot.name() + "\"");
  }
  GrossPlanOptions o;
  o.timing = settings;
  auto path = PlanGrossMotion(world, q0, q1, o, roadmap);
  if (!path.ok()) return path.status();
  return std::move(path->samples);
}

}  // namespace democap::robot
