#include "line.hpp"

#include <algorithm>
#include <cmath>

namespace rcm {

bool LineChecker::inside(const VecQ& q) const {
  Kinematics kin;
  kin.update(on_axis.model(), q, false);
  return (kin.tip - anchor).dot(axis) > threshold;
}

EdgeResult LineChecker::check_edge(const VecQ& q0, const VecQ& q1) const {
  const EdgeResult result = on_axis.check_edge(q0, q1);
  if (result.ok() && inside(q0) && inside(q1)) return through_port.check_edge(q0, q1);
  return result;
}

Line insertion_line(const LineChecker& checker, const VecQ& start, double s_from, double s_to, double step,
                    double tolerance, int iterations) {
  const int count = std::max(1, static_cast<int>(std::ceil(std::abs(s_to - s_from) / step)));
  const Model& model = checker.on_axis.model();
  Line line;
  line.path.push_back(start);
  for (int k = 1; k <= count; ++k) {
    const double s = s_from + (s_to - s_from) * k / count;
    const Tracked tracked = track_tip(model, line.path.back(), checker.anchor + s * checker.axis,
                                      checker.anchor, tolerance, iterations);
    LineFailure failure = LineFailure::none;
    if (tracked.residual > tolerance) failure = LineFailure::tracking;
    else if (!checker.is_valid(tracked.q)) failure = LineFailure::configuration;
    else if (!checker.check_edge(line.path.back(), tracked.q).ok()) failure = LineFailure::edge;
    if (failure != LineFailure::none) {
      line.failure = failure;
      line.failed_step = k;
      line.failed_q = tracked.q;
      line.residual = tracked.residual;
      return line;
    }
    line.path.push_back(tracked.q);
  }
  return line;
}

}  // namespace rcm
