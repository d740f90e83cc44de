// A cubic spline through points (rows) at increasing parameters, with zero first derivatives at
// both ends (scipy's bc_type="clamped").
#pragma once

#include <Eigen/Core>
#include <vector>

namespace rcm {

class ClampedSpline {
 public:
  ClampedSpline(std::vector<double> knots, Eigen::MatrixXd points);

  double end() const { return knots_.back(); }
  const std::vector<double>& knots() const { return knots_; }
  int dims() const { return static_cast<int>(points_.cols()); }
  // Value, first and second derivative at s (each a row of dims()).
  void evaluate(double s, Eigen::RowVectorXd* value, Eigen::RowVectorXd* first,
                Eigen::RowVectorXd* second) const;

 private:
  std::vector<double> knots_;
  Eigen::MatrixXd points_, curvature_;   // curvature_: second derivatives at the knots
};

}  // namespace rcm
