#include "model.hpp"

#include <cmath>

namespace rcm {

namespace {

// rotation * (rotation by angle about a unit axis); about z (every iiwa joint) only the first two
// columns mix.
Mat3 rotated(const Mat3& rotation, const Vec3& axis, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  if (axis.x() == 0.0 && axis.y() == 0.0 && axis.z() == 1.0) {
    Mat3 r;
    r.col(0) = c * rotation.col(0) + s * rotation.col(1);
    r.col(1) = c * rotation.col(1) - s * rotation.col(0);
    r.col(2) = rotation.col(2);
    return r;
  }
  return rotation * Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

}  // namespace

void Kinematics::update(const Model& model, const VecQ& q, bool with_capsules) {
  joints[0] = Pose{};
  for (int k = 0; k < kJoints; ++k) {
    const Pose placed = joints[k] * model.joint_placements[k];
    joints[k + 1] = {rotated(placed.rotation, model.axes[k], q[k]), placed.translation};
  }
  const Pose& last = joints[kJoints];
  flange = last * model.flange;
  tip = last.apply(model.tip.translation);
  if (!with_capsules) return;
  for (size_t i = 0; i < model.capsules.size(); ++i) {
    const Capsule& c = model.capsules[i];
    const Pose& frame = joints[c.joint];
    capsules[i] = {frame.apply(c.placement.translation),
                   frame.rotation * (c.placement.rotation.col(2) * c.half_length), c.half_length,
                   c.radius};
  }
}

bool z_axes(const Model& model) {
  for (const Vec3& axis : model.axes)
    if (!(axis.x() == 0.0 && axis.y() == 0.0 && axis.z() == 1.0)) return false;
  return true;
}

void tool_lanes(const Model& model, const Lanes* cos_q, const Lanes* sin_q, ToolLanes& out) {
  Lanes r[3][3], t[3];  // the chain so far: r[i][j] row i, column j
  for (int i = 0; i < 3; ++i) {
    t[i] = 0.0;
    for (int j = 0; j < 3; ++j) r[i][j] = i == j ? 1.0 : 0.0;
  }
  for (int k = 0; k < kJoints; ++k) {
    const Pose& p = model.joint_placements[k];
    Lanes placed[3][3];
    for (int i = 0; i < 3; ++i) {
      t[i] += r[i][0] * p.translation[0] + r[i][1] * p.translation[1] + r[i][2] * p.translation[2];
      for (int j = 0; j < 3; ++j)
        placed[i][j] = r[i][0] * p.rotation(0, j) + r[i][1] * p.rotation(1, j) + r[i][2] * p.rotation(2, j);
    }
    for (int i = 0; i < 3; ++i) {  // about z: as rotated()
      r[i][0] = cos_q[k] * placed[i][0] + sin_q[k] * placed[i][1];
      r[i][1] = cos_q[k] * placed[i][1] - sin_q[k] * placed[i][0];
      r[i][2] = placed[i][2];
    }
  }
  const Vec3 flange = model.flange.translation, tip = model.tip.translation;
  for (int i = 0; i < 3; ++i) {
    out.base[i] = r[i][0] * flange[0] + r[i][1] * flange[1] + r[i][2] * flange[2] + t[i];
    out.tip[i] = r[i][0] * tip[0] + r[i][1] * tip[1] + r[i][2] * tip[2] + t[i];
  }
}

Eigen::Matrix<double, 3, kJoints> point_jacobian(const Model& model, const Kinematics& kin,
                                                const Vec3& point) {
  Eigen::Matrix<double, 3, kJoints> jacobian;
  for (int k = 0; k < kJoints; ++k) {
    const Pose& frame = kin.joints[k + 1];
    const Vec3 axis = frame.rotation * model.axes[k];
    jacobian.col(k) = axis.cross(point - frame.translation);
  }
  return jacobian;
}

Eigen::Matrix<double, 6, kJoints> flange_jacobian(const Model& model, const Kinematics& kin) {
  Eigen::Matrix<double, 6, kJoints> jacobian;
  jacobian.topRows<3>() = point_jacobian(model, kin, kin.flange.translation);
  for (int k = 0; k < kJoints; ++k)
    jacobian.block<3, 1>(3, k) = kin.joints[k + 1].rotation * model.axes[k];
  return jacobian;
}

}  // namespace rcm
