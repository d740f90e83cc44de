#include <algorithm>

#include "planners.hpp"
#include "tree.hpp"

namespace rcm {

namespace {

struct Connection {
  int index;
  bool arrived;
};

// Grow `tree` from its nearest node towards `target` by (projected) walk steps.
Connection connect(const Space& space, Tree& tree, const VecQ& target, double step) {
  int index = tree.nearest(target);
  Path steps;
  space.walk(tree.q(index), target, step, steps);
  for (const VecQ& q : steps)
    index = tree.add(q, index, tree.cost(index) + (q - tree.q(index)).norm());
  return {index, (tree.q(index) - target).norm() <= 1e-9};
}

}  // namespace

Search rrt_connect(const Space& space, const Task& task, Random& random) {
  const Clock clock(task.time_limit);
  Tree start_tree(task.start), goal_tree(task.goal);
  Search search;
  search.best_distance = (task.start - task.goal).norm();
  auto solved = [&](Path path, int iteration) {
    search.path = std::move(path);
    search.iterations = iteration;
    search.nodes = start_tree.size() + goal_tree.size();
    search.best_distance = 0.0;
    search.time_to_first_solution = clock.elapsed();
    search.first_solution_iteration = iteration;
    search.first_solution_cost = length(search.path);
    search.stopped_by = "solved";
    return search;
  };
  // The direct connection first: on a smooth manifold it often succeeds.
  const Connection direct = connect(space, start_tree, task.goal, task.step);
  if (direct.arrived) return solved(start_tree.path_to(direct.index), 0);
  Tree* grow = &start_tree;
  Tree* other = &goal_tree;
  const Model& model = space.model();
  int iteration = 1;
  for (; task.go_on(iteration); ++iteration) {
    if (clock.out_of_time()) {
      search.iterations = iteration - 1;
      search.stopped_by = "time_limit";
      search.nodes = start_tree.size() + goal_tree.size();
      return search;
    }
    std::optional<VecQ> sample = random.in_box(model.lower, model.upper);
    if (space.projecting()) sample = space.project(*sample);
    if (sample) {
      const int size_before = grow->size();
      const Connection reached = connect(space, *grow, *sample, task.step);
      if (grow->size() > size_before) {  // it grew: try to join the other tree to its new end
        const Connection joined = connect(space, *other, grow->q(reached.index), task.step);
        search.best_distance = std::min(search.best_distance,
                                        (other->q(joined.index) - grow->q(reached.index)).norm());
        if (joined.arrived) {
          const bool forward = grow == &start_tree;
          Path path = start_tree.path_to(forward ? reached.index : joined.index);
          const Path back = goal_tree.path_to(forward ? joined.index : reached.index);
          path.insert(path.end(), back.rbegin() + 1, back.rend());
          return solved(std::move(path), iteration);
        }
      }
    }
    std::swap(grow, other);
  }
  search.iterations = iteration - 1;
  search.nodes = start_tree.size() + goal_tree.size();
  search.stopped_by = "max_iterations";
  return search;
}

}  // namespace rcm
