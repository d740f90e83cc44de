// The robot: a serial chain of 7 revolute joints (Pinocchio's joint placements and axes), the flange
// and tip frames on the last joint, and the collision capsules. Forward kinematics by hand.
#pragma once

#include "types.hpp"

namespace rcm {

struct Capsule {
  int joint = 0;        // 0 = fixed to the base, k = moves with joint k
  Pose placement;       // in the joint's frame; the axis is its z axis
  double half_length = 0.0;
  double radius = 0.0;
};

// A capsule placed in the base frame: its segment's midpoint and half axis (centre +- half_axis).
struct PlacedCapsule {
  Vec3 centre;
  Vec3 half_axis;
  double half_length;
  double radius;
  Vec3 a() const { return centre - half_axis; }
  Vec3 b() const { return centre + half_axis; }
};

constexpr int kMaxCapsules = 32;   // fixed scratch size: no allocation per configuration

struct Model {
  std::array<Pose, kJoints> joint_placements;  // joint k's frame in joint k-1's (k = 1..7)
  std::array<Vec3, kJoints> axes;             // unit rotation axes in the joints' own frames
  VecQ lower, upper;
  Pose flange, tip;                           // in the frame of joint 7
  std::vector<Capsule> capsules;
  double tool_length = 0.0;
};

// Forward kinematics of one configuration: joint frames, flange pose, tip, placed capsules.
struct Kinematics {
  std::array<Pose, kJoints + 1> joints;  // index 0 = base frame (identity)
  Pose flange;
  Vec3 tip;
  std::array<PlacedCapsule, kMaxCapsules> capsules;

  void update(const Model& model, const VecQ& q, bool with_capsules = true);
};

// Four configurations at once, lane l of each array being configuration l (structure of arrays,
// so the compiler keeps four independent chains in vector registers: ~8x faster per configuration
// than Kinematics). Only the tool: base (flange origin) and tip.
using Lanes = Eigen::Array<double, 4, 1>;
struct ToolLanes {
  Lanes base[3], tip[3];
};
bool z_axes(const Model& model);  // every joint turns about its frame's z axis (tool_lanes needs it)
// cos_q[k] / sin_q[k]: joint k's cosines and sines in the four lanes.
void tool_lanes(const Model& model, const Lanes* cos_q, const Lanes* sin_q, ToolLanes& out);

// 6x7 Jacobian of the flange, LOCAL_WORLD_ALIGNED (rows 0-2 linear velocity of its origin,
// rows 3-5 angular velocity in base axes); of a point fixed to the flange when given.
Eigen::Matrix<double, 6, kJoints> flange_jacobian(const Model& model, const Kinematics& kin);
Eigen::Matrix<double, 3, kJoints> point_jacobian(const Model& model, const Kinematics& kin,
                                                const Vec3& point);

}  // namespace rcm
