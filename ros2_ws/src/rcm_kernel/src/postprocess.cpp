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

// The RCM distances of four tools (rcm_distance's formula, lane by lane).
Lanes segment_distances(const ToolLanes& tool, const Vec3& point) {
  Lanes axis[3], to_point[3];
  for (int i = 0; i < 3; ++i) axis[i] = tool.tip[i] - tool.base[i], to_point[i] = point[i] - tool.base[i];
  const Lanes length = (axis[0].square() + axis[1].square() + axis[2].square()).sqrt();
  const Lanes inverse = length.inverse();
  for (int i = 0; i < 3; ++i) axis[i] *= inverse;
  const Lanes foot = to_point[0] * axis[0] + to_point[1] * axis[1] + to_point[2] * axis[2];
  Lanes squared = (foot - foot.max(0.0).min(length)).square();
  for (int i = 0; i < 3; ++i) squared += (to_point[i] - foot * axis[i]).square();
  return squared.sqrt();
}

// The largest RCM distance at q0 + (k / samples) delta, k = 1..samples, four samples at a time:
// lane l starts at sample l + 1. The joints' cosines and sines come from those of q0 and of one
// step (vectorised over the joints) by angle addition, not 14 trigonometric calls per sample;
// their rounding after a few thousand steps is ~1e-13 m, far below any figure reported.
double edge_rcm_error(const Model& model, const VecQ& q0, const VecQ& delta, int samples,
                      const Vec3& point) {
  using Joints = Eigen::Array<double, 8, 1>;  // 7 joints and a pad: two vector registers
  Joints start = Joints::Zero(), step = Joints::Zero();
  start.head<kJoints>() = q0.array();
  step.head<kJoints>() = delta.array() / static_cast<double>(samples);
  const Joints start_c = start.cos(), start_s = start.sin(), step_cs = step.cos(), step_sn = step.sin();
  Lanes c[kJoints], s[kJoints], advance_c[kJoints], advance_s[kJoints];
  for (int k = 0; k < kJoints; ++k) {
    const double step_c = step_cs[k], step_s = step_sn[k];
    double lane_c = start_c[k], lane_s = start_s[k];
    for (int l = 0; l < 4; ++l) {
      const double next_c = lane_c * step_c - lane_s * step_s;
      lane_s = lane_s * step_c + lane_c * step_s;
      lane_c = next_c;
      c[k][l] = lane_c, s[k][l] = lane_s;
    }
    const double twice_c = step_c * step_c - step_s * step_s, twice_s = 2.0 * step_c * step_s;
    advance_c[k] = twice_c * twice_c - twice_s * twice_s, advance_s[k] = 2.0 * twice_c * twice_s;
  }
  ToolLanes tool;
  double worst = 0.0;
  for (int first = 1; first <= samples; first += 4) {
    tool_lanes(model, c, s, tool);
    const Lanes distances = segment_distances(tool, point);
    worst = std::max(worst, distances.head(std::min(4, samples - first + 1)).maxCoeff());
    for (int k = 0; k < kJoints; ++k) {
      const Lanes next_c = c[k] * advance_c[k] - s[k] * advance_s[k];
      s[k] = s[k] * advance_c[k] + c[k] * advance_s[k];
      c[k] = next_c;
    }
  }
  return worst;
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
  const bool lanes = z_axes(model);
  double worst = rcm_distance(model, path.front(), point);
  for (size_t e = 0; e + 1 < path.size(); ++e) {
    const VecQ delta = path[e + 1] - path[e];
    const int samples = std::max(1, static_cast<int>(std::ceil(weights.dot(delta.cwiseAbs()) / resolution)));
    if (lanes) {
      worst = std::max(worst, edge_rcm_error(model, path[e], delta, samples, point));
      continue;
    }
    for (int k = 1; k <= samples; ++k)
      worst = std::max(worst, rcm_distance(model, path[e] + (static_cast<double>(k) / samples) * delta, point));
  }
  return worst;
}

}  // namespace rcm
