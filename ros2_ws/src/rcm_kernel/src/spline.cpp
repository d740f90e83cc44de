#include "spline.hpp"

#include <algorithm>

namespace rcm {

ClampedSpline::ClampedSpline(std::vector<double> knots, Eigen::MatrixXd points)
    : knots_(std::move(knots)), points_(std::move(points)) {
  const int n = static_cast<int>(knots_.size());
  // Tridiagonal system for the knots' second derivatives M: interior rows
  // h0 M(i-1) + 2 (h0 + h1) M(i) + h1 M(i+1) = 6 (slope(i) - slope(i-1)); clamped end rows
  // 2 h M(0) + h M(1) = 6 slope(0) and h M(n-2) + 2 h M(n-1) = -6 slope(n-2). Thomas algorithm.
  std::vector<double> lower(n, 0.0), diagonal(n), upper(n, 0.0);
  Eigen::MatrixXd rhs(n, points_.cols());
  for (int i = 0; i < n; ++i) {
    const double before = i > 0 ? knots_[i] - knots_[i - 1] : 0.0;
    const double after = i + 1 < n ? knots_[i + 1] - knots_[i] : 0.0;
    lower[i] = before;
    upper[i] = after;
    diagonal[i] = 2.0 * (before + after);
    rhs.row(i).setZero();
    if (after > 0.0) rhs.row(i) += 6.0 * (points_.row(i + 1) - points_.row(i)) / after;
    if (before > 0.0) rhs.row(i) -= 6.0 * (points_.row(i) - points_.row(i - 1)) / before;
  }
  for (int i = 1; i < n; ++i) {
    const double factor = lower[i] / diagonal[i - 1];
    diagonal[i] -= factor * upper[i - 1];
    rhs.row(i) -= factor * rhs.row(i - 1);
  }
  curvature_.resize(n, points_.cols());
  curvature_.row(n - 1) = rhs.row(n - 1) / diagonal[n - 1];
  for (int i = n - 2; i >= 0; --i)
    curvature_.row(i) = (rhs.row(i) - upper[i] * curvature_.row(i + 1)) / diagonal[i];
}

void ClampedSpline::evaluate(double s, Eigen::RowVectorXd* value, Eigen::RowVectorXd* first,
                             Eigen::RowVectorXd* second) const {
  s = std::min(std::max(s, knots_.front()), knots_.back());
  const long k = std::min<long>(
      static_cast<long>(std::upper_bound(knots_.begin(), knots_.end(), s) - knots_.begin()) - 1,
      static_cast<long>(knots_.size()) - 2);
  const double h = knots_[k + 1] - knots_[k];
  const double a = (knots_[k + 1] - s) / h, b = (s - knots_[k]) / h;
  const auto p0 = points_.row(k), p1 = points_.row(k + 1);
  const auto m0 = curvature_.row(k), m1 = curvature_.row(k + 1);
  if (value) *value = a * p0 + b * p1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * (h * h / 6.0);
  if (first) *first = (p1 - p0) / h - (3.0 * a * a - 1.0) * h / 6.0 * m0 + (3.0 * b * b - 1.0) * h / 6.0 * m1;
  if (second) *second = a * m0 + b * m1;
}

}  // namespace rcm
