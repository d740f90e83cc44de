// Bindings of the planning loops and post-processing: planners, walk, shortcut, densify, timing,
// dense RCM error, the insertion line. Each releases the GIL while it works.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "arrays.hpp"
#include "line.hpp"
#include "planners.hpp"
#include "postprocess.hpp"
#include "timing.hpp"

namespace rcm::py {

using namespace nb::literals;

namespace {

// A positive, finite number not below `least`: bounds the work of a call (steps, pieces, samples).
double at_least(double value, double least, const char* name) {
  if (!(value >= least) || !std::isfinite(value))
    throw std::invalid_argument(std::string(name) + " must be a finite number >= " + std::to_string(least));
  return value;
}

nb::dict search_dict(const Search& search) {
  nb::dict out;
  out["path"] = search.solved() ? nb::object(nb::cast(to_numpy(search.path))) : nb::none();
  out["iterations"] = search.iterations;
  out["nodes"] = search.nodes;
  out["best_distance"] = search.best_distance;
  out["time_to_first_solution"] = search.time_to_first_solution;
  out["first_solution_iteration"] = search.first_solution_iteration;
  out["first_solution_cost"] = search.first_solution_cost;
  out["stopped_by"] = search.stopped_by;
  return out;
}

nb::dict search(const Checker& checker, const std::string& planner, const Array& start, const Array& goal,
                double goal_tolerance, int max_iterations, double time_limit, double step, bool projection,
                Random& random, bool until_solved, double goal_bias, double extend_fraction,
                double neighbourhood_radius, int improvement_iterations) {
  const Task task{configuration(start, "start"), configuration(goal, "goal"), goal_tolerance, max_iterations,
                  time_limit, step, until_solved, improvement_iterations};
  at_least(step, 1e-6, "step");
  at_least(goal_tolerance, 1e-9, "goal_tolerance");
  if (!(time_limit >= 0.0 && time_limit <= 1e6) || max_iterations < 0 || improvement_iterations < 0)
    throw std::invalid_argument(
        "time_limit must be in [0, 1e6] s, max_iterations and improvement_iterations >= 0");
  const SeedSettings settings{goal_bias, extend_fraction, neighbourhood_radius};
  if (planner != "rrt_connect" && planner != "rrt" && planner != "rrt_star" && planner != "informed_rrt_star")
    throw std::invalid_argument("unknown planner '" + planner + "'");
  Search result;
  {
    nb::gil_scoped_release release;
    const Space space(checker, projection);
    if (planner == "rrt_connect") result = rrt_connect(space, task, random);
    else if (planner == "rrt") result = rrt(space, task, settings, random);
    else result = rrt_star(space, task, settings, random, planner == "informed_rrt_star");
  }
  return search_dict(result);
}

Out walk(const Checker& checker, bool projection, const Array& from, const Array& to, double step) {
  const VecQ a = configuration(from), b = configuration(to);
  at_least(step, 1e-6, "step");
  Path out;
  {
    nb::gil_scoped_release release;
    Space(checker, projection).walk(a, b, step, out);
  }
  return to_numpy(out);   // (0, 7) when no step was taken
}

nb::tuple shortcut_path(const Checker& checker, bool projection, const Array& path_array, Random& random,
                        double step, int attempts, int max_failures, double time_limit) {
  Path path = rcm::py::path(path_array);
  at_least(step, 1e-6, "step");
  ShortcutStats stats;
  {
    nb::gil_scoped_release release;
    path = shortcut(Space(checker, projection), std::move(path), random, step,
                    {attempts, max_failures, time_limit}, &stats);
  }
  return nb::make_tuple(to_numpy(path), stats.attempts, stats.gains);
}

Out densify_path(const Checker& checker, bool projection, const Array& path_array, double max_gap) {
  const Path path = rcm::py::path(path_array);
  at_least(max_gap, 1e-4, "max_gap");
  Path dense;
  {
    nb::gil_scoped_release release;
    dense = densify(Space(checker, projection), path, max_gap);
  }
  return to_numpy(dense);
}

nb::tuple timing(const Checker& checker, const Array& path_array, const Array& velocity, const Array& acceleration,
                 double period, double tip_speed, double tip_acceleration, const Checker* through_port,
                 const std::optional<Array>& anchor, const std::optional<Array>& axis, double threshold) {
  const Path path = rcm::py::path(path_array);
  const TimingLimits limits{configuration(velocity, "velocity_limit"), configuration(acceleration, "acceleration_limit"),
                            period, tip_speed, tip_acceleration};
  at_least(period, 1e-4, "period");
  if (!(limits.velocity.array() > 0.0).all() || !(limits.acceleration.array() > 0.0).all() ||
      !(tip_speed >= 0.0) || !(tip_acceleration > 0.0) || !std::isfinite(tip_speed + tip_acceleration))
    throw std::invalid_argument("the velocity / acceleration limits must be positive and finite");
  std::optional<LineChecker> line;
  if (through_port) {
    if (!anchor || !axis) throw std::invalid_argument("a line's timing needs its anchor and axis");
    line.emplace(LineChecker{checker, *through_port, vec3(*anchor, "anchor"), vec3(*axis, "axis"), threshold});
  }
  Trajectory trajectory;
  {
    nb::gil_scoped_release release;
    const EdgeTest edge_ok = [&](const VecQ& a, const VecQ& b) {
      return (line ? line->check_edge(a, b) : checker.check_edge(a, b)).ok();
    };
    trajectory = time_parameterize(checker.model(), path, limits, edge_ok);
  }
  return nb::make_tuple(to_numpy(trajectory.times, {trajectory.times.size()}), to_numpy(trajectory.positions),
                        to_numpy(trajectory.velocities));
}

double rcm_error(const Checker& checker, const Array& path_array, const Array& point, const Array& weights,
                 double resolution) {
  const Path path = rcm::py::path(path_array);
  const Vec3 p = vec3(point, "point");
  const VecQ w = configuration(weights, "weights");
  at_least(resolution, 1e-5, "resolution");
  nb::gil_scoped_release release;
  return max_rcm_error(checker.model(), path, p, w, resolution);
}

// The figures of a path (metrics.path_metrics): its joint-space length, the distance of its end
// from the goal, and the dense RCM error over waypoints [first, last) (NaN when that is empty).
nb::tuple path_figures(const Checker& checker, const Array& path_array, const Array& goal_array,
                       const Array& point, const Array& weights, double resolution, int first,
                       int last) {
  const Path path = rcm::py::path(path_array);
  const VecQ goal = configuration(goal_array, "goal"), w = configuration(weights, "weights");
  const Vec3 p = vec3(point, "point");
  at_least(resolution, 1e-5, "resolution");
  if (first < 0 || last > static_cast<int>(path.size()) || first > last)
    throw std::invalid_argument("first / last: not a range of the path's waypoints");
  double length = 0.0, rcm = std::numeric_limits<double>::quiet_NaN();
  {
    nb::gil_scoped_release release;
    for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
    if (last > first)
      rcm = max_rcm_error(checker.model(), Path(path.begin() + first, path.begin() + last), p, w,
                          resolution);
  }
  return nb::make_tuple(length, (path.back() - goal).norm(), rcm);
}

nb::tuple line(const Checker& on_axis, const Checker& through_port, const Array& q, const Array& anchor,
               const Array& axis, double s_from, double s_to, double step, double threshold, double tolerance,
               int iterations) {
  const LineChecker checker{on_axis, through_port, vec3(anchor, "anchor"), vec3(axis, "axis"), threshold};
  const VecQ start = configuration(q);
  at_least(step, 1e-5, "step");
  if (!std::isfinite(s_from) || !std::isfinite(s_to) || std::abs(s_to - s_from) > 10.0 ||
      !std::isfinite(threshold) || !(tolerance > 0.0) || iterations < 0)
    throw std::invalid_argument("the line's depths must be finite (at most 10 m apart), tolerance positive");
  Line result;
  {
    nb::gil_scoped_release release;
    result = insertion_line(checker, start, s_from, s_to, step, tolerance, iterations);
  }
  return nb::make_tuple(to_numpy(result.path), static_cast<int>(result.failure), result.failed_step,
                        to_numpy(result.failed_q), result.residual);
}

}  // namespace

void bind_planning(nb::module_& m) {
  nb::class_<Random>(m, "Random",
                     "The kernel's generator (xoshiro256**); seed 0 = nondeterministic. One per "
                     "request: not for sharing between threads.")
      .def(nb::init<uint64_t>(), "seed"_a)
      .def("uniform", [](Random& r) { return r.uniform(); });
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const TimingError& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
  m.def("search", &search, "checker"_a, "planner"_a, "start"_a, "goal"_a, "goal_tolerance"_a, "max_iterations"_a,
        "time_limit"_a, "step"_a, "projection"_a, "random"_a, "until_solved"_a, "goal_bias"_a = 0.7,
        "extend_fraction"_a = 0.05,
        "neighbourhood_radius"_a = 0.03, "improvement_iterations"_a = 0);
  m.def("walk", &walk, "checker"_a, "projection"_a, "q_from"_a, "q_to"_a, "step"_a);
  m.def("shortcut", &shortcut_path, "checker"_a, "projection"_a, "path"_a, "random"_a, "step"_a, "attempts"_a,
        "max_failures"_a, "time_limit"_a);
  m.def("densify", &densify_path, "checker"_a, "projection"_a, "path"_a, "max_gap"_a);
  m.def("time_parameterize", &timing, "checker"_a, "path"_a, "velocity_limit"_a, "acceleration_limit"_a,
        "period"_a, "tip_speed"_a = 0.0, "tip_acceleration"_a = 0.05, "through_port"_a = nb::none(),
        "anchor"_a = nb::none(), "axis"_a = nb::none(), "threshold"_a = 0.0);
  m.def("max_rcm_error", &rcm_error, "checker"_a, "path"_a, "point"_a, "weights"_a, "resolution"_a);
  m.def("path_figures", &path_figures, "checker"_a, "path"_a, "goal"_a, "point"_a, "weights"_a,
        "resolution"_a, "first"_a, "last"_a,
        "(path length [rad], distance to goal [rad], max RCM error [m] over [first, last)).");
  m.def("insertion_line", &line, "on_axis"_a, "through_port"_a, "q"_a, "anchor"_a, "axis"_a, "s_from"_a,
        "s_to"_a, "step"_a, "threshold"_a, "tolerance"_a, "iterations"_a);
}

}  // namespace rcm::py
