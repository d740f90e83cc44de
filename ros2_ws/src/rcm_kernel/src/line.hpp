// The straight insertion / retraction line (insertion.InsertionPlanner._line of the reference):
// the tip on anchor + s axis every step, each configuration tracked from the last one, checked
// with the line's two checkers (on_axis always; through_port too once the tip is past the port).
#pragma once

#include "checker.hpp"
#include "projection.hpp"

namespace rcm {

struct LineChecker {
  const Checker& on_axis;
  const Checker& through_port;
  Vec3 anchor, axis;
  double threshold;   // m past the anchor along the axis: "inside"

  bool inside(const VecQ& q) const;
  bool is_valid(const VecQ& q) const { return (inside(q) ? through_port : on_axis).is_valid(q); }
  EdgeResult check_edge(const VecQ& q0, const VecQ& q1) const;
};

enum class LineFailure { none = 0, tracking = 1, configuration = 2, edge = 3 };

struct Line {
  Path path;                      // up to the last good configuration
  LineFailure failure = LineFailure::none;
  int failed_step = 0;            // 1-based step of the failure
  VecQ failed_q = VecQ::Zero();   // the configuration that failed (tracked, or checked)
  double residual = 0.0;          // m, of the failed tracking
};

Line insertion_line(const LineChecker& checker, const VecQ& q, double s_from, double s_to, double step,
                    double tolerance, int iterations);

}  // namespace rcm
