// The certified edge check (checks.ValidityChecker.check_edge of the reference, step for step):
// a sample with margin m certifies every configuration within m / rate of it along the edge.
#include <algorithm>
#include <cmath>
#include <limits>

#include "checker.hpp"

namespace rcm {

EdgeResult Checker::check_edge(const VecQ& q0, const VecQ& q1) const {
  if (options_.nodes_only)
    return {is_valid(q1) ? EdgeStatus::ok : EdgeStatus::end_invalid, 1, 1.0};
  if (options_.joint_limits && !(within_limits(q0) && within_limits(q1)))
    return {EdgeStatus::joint_limits, 0, 0.0};   // the joint box is convex: ends inside suffice
  const VecQ delta = q1 - q0;
  const VecQ magnitude = delta.cwiseAbs();
  // Bound on |d check| per unit of edge fraction; checks the edge cannot change get ~0, hence a
  // huge radius.
  std::vector<double> rates;
  rates.reserve(checks());
  for (const Row& row : rows_) rates.push_back(std::max(row.weights.dot(magnitude), 1e-300));
  for (const Pair& pair : pairs_) rates.push_back(std::max(pair.weights.dot(magnitude), 1e-300));
  int samples = 0;
  PairMemory memory{std::vector<double>(pairs_.size(), -std::numeric_limits<double>::infinity()),
                    std::vector<double>(pairs_.size(), 0.0)};
  auto radius_at = [&](double s) {
    ++samples;
    return certified_radius(q0 + s * delta, s, rates, memory);
  };
  // Balls around samples must chain from 0 to 1. Each new sample is placed one expected radius
  // past the covered part, so that its own ball reaches back; if it does not, a sample at the
  // edge of the covered part closes the gap.
  double radius = radius_at(0.0);
  if (radius < 0.0) return {EdgeStatus::start_failed, samples, 0.0};
  double covered = radius;
  while (covered < 1.0) {
    if (radius < options_.min_edge_step) return explain_stall(q0, delta, covered, samples);
    const double ahead = std::min(1.0, covered + 0.9 * radius);
    const double ahead_radius = radius_at(ahead);
    if (ahead_radius >= 0.0 && ahead - ahead_radius <= covered) {
      covered = ahead + ahead_radius;
      radius = ahead_radius;
      continue;
    }
    radius = radius_at(covered);
    if (radius < 0.0) return {EdgeStatus::failed, samples, covered};
    covered += radius;
  }
  return {EdgeStatus::ok, samples, 1.0};
}

EdgeResult Checker::explain_stall(const VecQ& q0, const VecQ& delta, double stalled_at,
                                  int samples) const {
  // Certified steps shrank below min_edge_step: probe on at doubling distances for a violation;
  // none means the edge grazes a limit closer than can be certified.
  double gap = options_.min_edge_step;
  while (stalled_at + gap <= 1.0) {
    ++samples;
    if (!margins_ok(q0 + (stalled_at + gap) * delta))
      return {EdgeStatus::failed, samples, stalled_at + gap};
    gap *= 2.0;
  }
  return {EdgeStatus::not_certified, samples, stalled_at};
}

}  // namespace rcm
