#include "projection.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace rcm {

namespace {

VecQ clamped(const Model& model, const VecQ& q) {
  return q.cwiseMax(model.lower).cwiseMin(model.upper);
}

// The 2-row residual at a configuration whose kinematics (and flange Jacobian) are known.
Eigen::Vector2d rcm_rows(const Kinematics& kin, const Eigen::Matrix<double, 6, kJoints>* flange,
                         const Vec3& point, RcmJacobian* jacobian) {
  const Mat3& rotation = kin.flange.rotation;
  const Vec3 offset = point - kin.flange.translation;
  Eigen::Vector2d residual(rotation.col(0).dot(offset), rotation.col(1).dot(offset));
  if (jacobian) {
    // d/dt axis . (p - b) = (axis x (p - b)) . w - axis . v
    for (int row = 0; row < 2; ++row) {
      const Vec3 axis = rotation.col(row);
      jacobian->row(row) = axis.cross(offset).transpose() * flange->bottomRows<3>() -
                           axis.transpose() * flange->topRows<3>();
    }
  }
  return residual;
}

}  // namespace

Eigen::Vector2d rcm_residual(const Model& model, const VecQ& q, const Vec3& point,
                             RcmJacobian* jacobian) {
  Kinematics kin;
  kin.update(model, q, false);
  if (!jacobian) return rcm_rows(kin, nullptr, point, nullptr);
  const Eigen::Matrix<double, 6, kJoints> flange = flange_jacobian(model, kin);
  return rcm_rows(kin, &flange, point, jacobian);
}

Eigen::Matrix<double, 5, 1> tip_residual(const Model& model, const VecQ& q, const Vec3& target,
                                         const Vec3& anchor, TipJacobian* jacobian) {
  Kinematics kin;
  kin.update(model, q, false);
  const Eigen::Matrix<double, 6, kJoints> flange = flange_jacobian(model, kin);
  RcmJacobian rcm_jacobian;
  Eigen::Matrix<double, 5, 1> residual;
  residual.head<3>() = kin.tip - target;
  residual.tail<2>() = rcm_rows(kin, &flange, anchor, jacobian ? &rcm_jacobian : nullptr);
  if (jacobian) {
    // v_tip = v_flange + w x lever
    const Vec3 lever = kin.tip - kin.flange.translation;
    for (int k = 0; k < kJoints; ++k)
      jacobian->block<3, 1>(0, k) =
          flange.block<3, 1>(0, k) + flange.block<3, 1>(3, k).cross(lever);
    jacobian->bottomRows<2>() = rcm_jacobian;
  }
  return residual;
}

Projection project_to_rcm(const Model& model, const VecQ& start, const Vec3& point,
                          const ProjectionOptions& options) {
  VecQ q = clamped(model, start);
  double norm = 0.0;
  for (int iteration = 0; iteration <= options.max_iterations; ++iteration) {
    RcmJacobian jacobian;
    const Eigen::Vector2d residual = rcm_residual(model, q, point, &jacobian);
    norm = residual.norm();
    if (norm <= options.tolerance) return {q, norm, iteration, true};
    if (iteration == options.max_iterations) break;
    const Eigen::Matrix2d normal =
        jacobian * jacobian.transpose() + options.damping * Eigen::Matrix2d::Identity();
    VecQ step = -jacobian.transpose() * normal.partialPivLu().solve(residual);
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > options.max_step) step *= options.max_step / largest;
    q = clamped(model, q + step);
  }
  return {q, norm, options.max_iterations, false};
}

Tracked track_tip(const Model& model, const VecQ& start, const Vec3& target, const Vec3& anchor,
                  double tolerance, int iterations, double damping) {
  VecQ q = start;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    TipJacobian jacobian;
    const Eigen::Matrix<double, 5, 1> residual = tip_residual(model, q, target, anchor, &jacobian);
    if (residual.norm() <= tolerance) return {q, residual.norm()};
    const Eigen::Matrix<double, 5, 5> normal =
        jacobian * jacobian.transpose() + damping * Eigen::Matrix<double, 5, 5>::Identity();
    q = clamped(model, q - jacobian.transpose() * normal.partialPivLu().solve(residual));
  }
  return {q, tip_residual(model, q, target, anchor).norm()};
}

}  // namespace rcm
