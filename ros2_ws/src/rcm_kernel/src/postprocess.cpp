#include "postprocess.hpp"

#include <algorithm>
#include <cmath>

#include "planners.hpp"

namespace rcm {

namespace {

// The stretch i..j replaced by a direct connection: a projected walk or a straight checked edge.
bool bridge(const Space& space, const Path& path, size_t i, size_t j, double step, Path& out) {
  out.assign(1, path[i]);
  if (space.projecting()) {
    space.walk(path[i], path[j], step, out);
    return (out.back() - path[j]).norm() <= 1e-9;
  }
  if (!space.checker().check_edge(path[i], path[j]).ok()) return false;
  out.push_back(path[j]);
  return true;
}

double rcm_distance(const Model& model, const VecQ& q, const Vec3& point) {
  Kinematics kin;
  kin.update(model, q, false);
  const Vec3 base = kin.flange.translation, along = kin.tip - base;
  const double length = along.norm();
  const Vec3 axis = along / length, to_point = point - base;
  const double foot = to_point.dot(axis), clamped = std::min(std::max(foot, 0.0), length);
  return std::sqrt((to_point - foot * axis).squaredNorm() + (foot - clamped) * (foot - clamped));
}

}  // namespace

Path shortcut(const Space& space, Path path, Random& random, double step, const ShortcutBudget& budget,
              ShortcutStats* stats) {
  const Clock clock(budget.time_limit);
  int failures = 0;
  ShortcutStats counted;
  Path connection;
  for (int attempt = 0; attempt < budget.attempts; ++attempt) {
    const int allowed = budget.max_failures >= 0 ? budget.max_failures : 2 * static_cast<int>(path.size());
    if (path.size() < 3 || failures > allowed || clock.out_of_time()) break;
    size_t i = random.index(path.size()), j = random.index(path.size() - 1);
    if (j >= i) ++j;   // two distinct waypoints
    if (i > j) std::swap(i, j);
    if (j - i < 2) continue;
    ++counted.attempts;
    ++failures;
    const double stretch = length(path, i, j);
    if (stretch - (path[j] - path[i]).norm() <= 1e-3 * stretch) continue;   // nearly straight
    if (!bridge(space, path, i, j, step, connection)) continue;
    if (length(connection) < stretch - 1e-9) {
      Path shorter(path.begin(), path.begin() + static_cast<long>(i));
      shorter.insert(shorter.end(), connection.begin(), connection.end());
      shorter.insert(shorter.end(), path.begin() + static_cast<long>(j) + 1, path.end());
      path = std::move(shorter);
      failures = 0;
      ++counted.gains;
    }
  }
  if (stats) *stats = counted;
  return path;
}

Path densify(const Space& space, const Path& path, double max_gap) {
  Path dense{path.front()};
  for (size_t e = 0; e + 1 < path.size(); ++e) {
    const VecQ &q0 = path[e], &q1 = path[e + 1];
    const int pieces = std::max(1, static_cast<int>(std::ceil((q1 - q0).norm() / max_gap)));
    Path inner;
    for (int k = 1; k < pieces; ++k) inner.push_back(q0 + (q1 - q0) * k / pieces);
    if (space.projecting() && !inner.empty()) {
      // Pulled onto the manifold, unless a projection or one of the new edges fails.
      Path chain{q0};
      for (const VecQ& q : inner) {
        const std::optional<VecQ> projected = space.project(q);
        if (!projected) break;
        chain.push_back(*projected);
      }
      if (chain.size() == inner.size() + 1) {
        chain.push_back(q1);
        bool edges_ok = true;
        for (size_t k = 0; edges_ok && k + 1 < chain.size(); ++k)
          edges_ok = space.checker().check_edge(chain[k], chain[k + 1]).ok();
        if (edges_ok) inner.assign(chain.begin() + 1, chain.end() - 1);
      }
    }
    dense.insert(dense.end(), inner.begin(), inner.end());
    dense.push_back(q1);
  }
  return dense;
}

double max_rcm_error(const Model& model, const Path& path, const Vec3& point, const VecQ& weights,
                     double resolution) {
  double worst = rcm_distance(model, path.front(), point);
  for (size_t e = 0; e + 1 < path.size(); ++e) {
    const VecQ delta = path[e + 1] - path[e];
    const int samples = std::max(1, static_cast<int>(std::ceil(weights.dot(delta.cwiseAbs()) / resolution)));
    for (int k = 1; k <= samples; ++k)
      worst = std::max(worst, rcm_distance(model, path[e] + (static_cast<double>(k) / samples) * delta, point));
  }
  return worst;
}

}  // namespace rcm
