// Onto the RCM manifold (projection.project_to_rcm of the reference) and the tip tracker of the
// insertion line (ik.track_tip): damped minimum-norm Gauss-Newton inside the joint limits.
#pragma once

#include "model.hpp"

namespace rcm {

using RcmJacobian = Eigen::Matrix<double, 2, kJoints>;
using TipJacobian = Eigen::Matrix<double, 5, kJoints>;

// [x . (p - b), y . (p - b)] (b the tool base, x, y the flange axes) and its Jacobian.
Eigen::Vector2d rcm_residual(const Model& model, const VecQ& q, const Vec3& point,
                             RcmJacobian* jacobian = nullptr);
// [tip - target, rcm residual about anchor] and its Jacobian.
Eigen::Matrix<double, 5, 1> tip_residual(const Model& model, const VecQ& q, const Vec3& target,
                                         const Vec3& anchor, TipJacobian* jacobian = nullptr);

struct ProjectionOptions {
  double tolerance = 1e-9;
  int max_iterations = 30;
  double damping = 1e-6;
  double max_step = 0.5;
};

struct Projection {
  VecQ q;
  double residual;
  int iterations;
  bool converged;
};

Projection project_to_rcm(const Model& model, const VecQ& q, const Vec3& point,
                          const ProjectionOptions& options = {});

struct Tracked {
  VecQ q;
  double residual;
};

Tracked track_tip(const Model& model, const VecQ& q, const Vec3& target, const Vec3& anchor,
                  double tolerance, int iterations, double damping = 1e-10);

}  // namespace rcm
