// Fixed-size linear algebra of the kernel (Eigen) and the joint-space vector type.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <vector>

namespace rcm {

constexpr int kJoints = 7;

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using VecQ = Eigen::Matrix<double, kJoints, 1>;
using Path = std::vector<VecQ>;

// A rigid transform: x -> rotation * x + translation.
struct Pose {
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();

  Vec3 apply(const Vec3& x) const { return rotation * x + translation; }
  Pose operator*(const Pose& other) const {
    return {rotation * other.rotation, rotation * other.translation + translation};
  }
};

}  // namespace rcm
