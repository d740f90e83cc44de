// The seed planners (planners.SeedRRT / SeedRRTStar / SeedInformedRRTStar of the reference).
#include <algorithm>
#include <cmath>
#include <limits>

#include "planners.hpp"
#include "tree.hpp"

namespace rcm {

namespace {

class SeedLoop {
 public:
  SeedLoop(const Space& space, const Task& task, const SeedSettings& settings, Random& random)
      : space_(space), task_(task), settings_(settings), random_(random), tree_(task.start) {}

  VecQ sample() {
    if (random_.uniform() < settings_.goal_bias) return task_.goal;
    return random_.in_box(space_.model().lower, space_.model().upper);
  }

  // Nearest node and a checked step of min(extend_fraction * distance, max step) towards q_rand.
  std::optional<std::pair<int, VecQ>> extend(const VecQ& q_rand) {
    const int near = tree_.nearest(q_rand);
    const double distance = (q_rand - tree_.q(near)).norm();
    if (distance == 0.0) return std::nullopt;
    const std::optional<VecQ> q_new =
        space_.steer(tree_.q(near), q_rand, std::min(settings_.extend_fraction * distance, task_.step));
    if (!q_new || !edge_ok(tree_.q(near), *q_new)) return std::nullopt;
    return std::make_pair(near, *q_new);
  }

  bool edge_ok(const VecQ& a, const VecQ& b) const { return space_.checker().check_edge(a, b).ok(); }

  // The cheapest node within the goal tolerance (cost plus the rest of the way), or -1.
  int goal_node() const {
    int best = -1;
    double best_cost = std::numeric_limits<double>::infinity();
    for (int i = 0; i < tree_.size(); ++i) {
      const double distance = (tree_.q(i) - task_.goal).norm();
      if (distance <= task_.goal_tolerance && tree_.cost(i) + distance < best_cost)
        best = i, best_cost = tree_.cost(i) + distance;
    }
    return best;
  }

  const Space& space_;
  const Task& task_;
  const SeedSettings& settings_;
  Random& random_;
  Tree tree_;
};

// Samples of the prolate hyperspheroid with foci start and goal and transverse diameter c_best
// (Gammell et al.): where a shorter path must lie.
class InformedSampler {
 public:
  explicit InformedSampler(const Task& task) : centre_((task.start + task.goal) / 2) {
    c_min_ = (task.goal - task.start).norm();
    // Householder reflection taking the first axis onto start -> goal (the spheroid is symmetric
    // about that axis, so a reflection serves as well as a rotation).
    const VecQ axis = c_min_ > 0.0 ? VecQ((task.goal - task.start) / c_min_) : VecQ::Unit(0);
    const VecQ v = VecQ::Unit(0) - axis;
    frame_ = Eigen::Matrix<double, kJoints, kJoints>::Identity();
    if (v.squaredNorm() > 1e-24) frame_ -= 2.0 * v * v.transpose() / v.squaredNorm();
  }

  double c_min() const { return c_min_; }

  VecQ sample(double c_best, Random& random) const {
    VecQ radii = VecQ::Constant(std::sqrt(c_best * c_best - c_min_ * c_min_) / 2);
    radii[0] = c_best / 2;
    VecQ ball;
    for (int k = 0; k < kJoints; ++k) ball[k] = random.normal();
    ball *= std::pow(random.uniform(), 1.0 / kJoints) / ball.norm();
    return frame_ * radii.cwiseProduct(ball) + centre_;
  }

 private:
  VecQ centre_;
  double c_min_;
  Eigen::Matrix<double, kJoints, kJoints> frame_;
};

}  // namespace

Search rrt(const Space& space, const Task& task, const SeedSettings& settings, Random& random) {
  const Clock clock(task.time_limit);
  SeedLoop loop(space, task, settings, random);
  Search search;
  search.best_distance = (task.start - task.goal).norm();
  for (int iteration = 1;; ++iteration) {
    if (!task.go_on(iteration)) {
      search.iterations = iteration - 1;
      search.stopped_by = "max_iterations";
      break;
    }
    if (clock.out_of_time()) {
      search.iterations = iteration - 1;
      search.stopped_by = "time_limit";
      break;
    }
    const auto extension = loop.extend(loop.sample());
    if (!extension) continue;
    const auto& [near, q_new] = *extension;
    const int index = loop.tree_.add(q_new, near, loop.tree_.cost(near) + (q_new - loop.tree_.q(near)).norm());
    const double distance = (q_new - task.goal).norm();
    search.best_distance = std::min(search.best_distance, distance);
    if (distance <= task.goal_tolerance) {
      search.path = loop.tree_.path_to(index);
      search.iterations = search.first_solution_iteration = iteration;
      search.first_solution_cost = loop.tree_.cost(index) + distance;
      search.time_to_first_solution = clock.elapsed();
      search.best_distance = distance;
      search.stopped_by = "solved";
      break;
    }
  }
  search.nodes = loop.tree_.size();
  return search;
}

namespace {

// One RRT* iteration's tree update: choose the parent within the neighbourhood, then rewire.
void add_with_rewiring(SeedLoop& loop, const Clock& clock, int near, const VecQ& q_new) {
  Tree& tree = loop.tree_;
  int parent = near;
  double cost = tree.cost(near) + (q_new - tree.q(near)).norm();
  const std::vector<int> neighbours = tree.near(q_new, loop.settings_.neighbourhood_radius);
  for (int candidate : neighbours) {
    if (clock.out_of_time()) break;   // a dense neighbourhood costs many edge checks
    const double candidate_cost = tree.cost(candidate) + (q_new - tree.q(candidate)).norm();
    if (candidate_cost < cost && loop.edge_ok(tree.q(candidate), q_new)) parent = candidate, cost = candidate_cost;
  }
  const int index = tree.add(q_new, parent, cost);
  for (int neighbour : neighbours) {
    if (neighbour == parent) continue;
    if (clock.out_of_time()) break;
    const double through_new = cost + (tree.q(neighbour) - q_new).norm();
    if (through_new < tree.cost(neighbour) && loop.edge_ok(q_new, tree.q(neighbour)))
      tree.reparent(neighbour, index, through_new);
  }
}

// Once solved: the goal (with the goal bias, or when no shorter path can exist), else the
// spheroid's samples, the first of 100 inside the joint box (a uniform one if none is).
VecQ informed_sample(SeedLoop& loop, const InformedSampler& sampler, int goal_node) {
  const Task& task = loop.task_;
  if (loop.random_.uniform() < loop.settings_.goal_bias) return task.goal;
  const double c_best = loop.tree_.cost(goal_node) + (loop.tree_.q(goal_node) - task.goal).norm();
  if (c_best <= sampler.c_min()) return task.goal;
  for (int attempt = 0; attempt < 100; ++attempt) {
    const VecQ q = sampler.sample(c_best, loop.random_);
    if (loop.space_.checker().within_limits(q)) return q;
  }
  return loop.random_.in_box(loop.space_.model().lower, loop.space_.model().upper);
}

}  // namespace

Search rrt_star(const Space& space, const Task& task, const SeedSettings& settings, Random& random,
                bool informed) {
  const Clock clock(task.time_limit);
  SeedLoop loop(space, task, settings, random);
  const InformedSampler sampler(task);
  Search search;
  search.best_distance = (task.start - task.goal).norm();
  int goal_node = -1, iteration = 0;
  search.stopped_by = "max_iterations";
  while (task.go_on(iteration + 1, search.first_solution_iteration)) {
    if (clock.out_of_time()) {
      search.stopped_by = "time_limit";
      break;
    }
    ++iteration;
    const VecQ q_rand = goal_node >= 0 && informed ? informed_sample(loop, sampler, goal_node)
                                                   : loop.sample();
    const auto extension = loop.extend(q_rand);
    if (!extension) continue;
    add_with_rewiring(loop, clock, extension->first, extension->second);
    search.best_distance = std::min(search.best_distance, (extension->second - task.goal).norm());
    if (search.best_distance <= task.goal_tolerance) {
      goal_node = loop.goal_node();
      if (search.first_solution_iteration < 0) {
        search.first_solution_iteration = iteration;
        search.first_solution_cost =
            loop.tree_.cost(goal_node) + (loop.tree_.q(goal_node) - task.goal).norm();
        search.time_to_first_solution = clock.elapsed();
      }
    }
  }
  search.iterations = iteration;
  search.nodes = loop.tree_.size();
  goal_node = loop.goal_node();
  if (goal_node < 0) return search;
  search.path = loop.tree_.path_to(goal_node);
  search.best_distance = (loop.tree_.q(goal_node) - task.goal).norm();
  search.stopped_by = "solved";
  return search;
}

}  // namespace rcm
