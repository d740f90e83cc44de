#include "space.hpp"

#include <algorithm>

namespace rcm {

// Projection converges well below any tolerance, so that straight edges between projected nodes
// stay within a small fraction of it.
constexpr double kProjectionTolerance = 1e-7;
constexpr int kProjectionIterations = 12;

double length(const Path& path, size_t first, size_t last) {
  last = std::min(last, path.size() ? path.size() - 1 : 0);
  double total = 0.0;
  for (size_t i = first; i < last; ++i) total += (path[i + 1] - path[i]).norm();
  return total;
}

std::optional<VecQ> Space::project(const VecQ& q) const {
  ProjectionOptions options;
  options.tolerance = kProjectionTolerance;
  options.max_iterations = kProjectionIterations;
  const Projection result = project_to_rcm(model(), q, checker_.constraint().point, options);
  if (!result.converged) return std::nullopt;
  return result.q;
}

std::optional<VecQ> Space::steer(const VecQ& from, const VecQ& to, double step) const {
  const VecQ delta = to - from;
  const double distance = delta.norm();
  const VecQ q = distance <= step ? to : VecQ(from + delta * (step / distance));
  return projection_ ? project(q) : std::optional<VecQ>(q);
}

void Space::walk(const VecQ& from, const VecQ& to, double step, Path& out) const {
  VecQ q = from;
  double distance = (to - from).norm();
  while (distance > 1e-9) {
    // The last step goes straight to `to`, also when it lies off the manifold (a raw start or
    // goal), where projected steps would never arrive.
    if (distance <= step && checker_.check_edge(q, to).ok()) {
      out.push_back(to);
      return;
    }
    const std::optional<VecQ> next = steer(q, to, step);
    if (!next) return;
    const double next_distance = (to - *next).norm();
    if (next_distance >= distance || !checker_.check_edge(q, *next).ok()) return;
    q = *next;
    distance = next_distance;
    out.push_back(q);
  }
}

}  // namespace rcm
