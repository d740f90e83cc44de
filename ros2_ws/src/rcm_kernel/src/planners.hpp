// The planners' loops (search.py of the reference): rrt_connect (CBiRRT: projected steps on the
// manifold) and the seed planners rrt, rrt_star, informed_rrt_star. As the reference: with
// until_solved (max_iterations is the planner's default, not the request's), a planner without a
// path at max_iterations goes on until the first solution or the time limit; the star planners
// then improve it for improvement_iterations more (they stop at max(max_iterations, the first
// solution's iteration + improvement_iterations)). A request's max_iterations bounds them all.
#pragma once

#include <chrono>
#include <string>

#include "random.hpp"
#include "space.hpp"

namespace rcm {

struct Task {
  VecQ start, goal;
  double goal_tolerance = 0.005;   // rad
  int max_iterations = 300;
  double time_limit = 10.0;        // s
  double step = 0.15;              // rad
  bool until_solved = true;        // past max_iterations without a path: on to the first solution
  int improvement_iterations = 0;  // with until_solved: iterations that improve the first solution

  // Whether iteration `iteration` runs, given the iteration of the first solution (-1: none yet):
  // search.Planner._go_on of the reference.
  bool go_on(int iteration, int first_solution = -1) const {
    if (iteration <= max_iterations) return true;
    if (!until_solved) return false;
    return first_solution < 0 || iteration <= first_solution + improvement_iterations;
  }
};

struct SeedSettings {
  double goal_bias = 0.7;
  double extend_fraction = 0.05;
  double neighbourhood_radius = 0.03;
};

struct Search {
  Path path;                       // empty: no solution
  int iterations = 0;
  int nodes = 0;
  double best_distance = 0.0;      // rad, closest approach to the goal (or the other tree)
  double time_to_first_solution = -1.0;   // s, -1 = none
  int first_solution_iteration = -1;
  double first_solution_cost = -1.0;      // rad, its length plus the rest to the goal; -1 = none
  std::string stopped_by;          // "solved", "iterations" or "time_limit"
  bool solved() const { return !path.empty(); }
};

class Clock {
 public:
  explicit Clock(double limit)
      : started_(std::chrono::steady_clock::now()), limit_(limit) {}
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  }
  bool out_of_time() const { return elapsed() > limit_; }

 private:
  std::chrono::steady_clock::time_point started_;
  double limit_;
};

Search rrt_connect(const Space& space, const Task& task, Random& random);
Search rrt(const Space& space, const Task& task, const SeedSettings& settings, Random& random);
Search rrt_star(const Space& space, const Task& task, const SeedSettings& settings, Random& random,
                bool informed);

}  // namespace rcm
