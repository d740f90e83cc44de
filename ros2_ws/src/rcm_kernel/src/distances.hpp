// Distances between a robot capsule and the other shapes, exact (closed form where one exists,
// otherwise a convex 1-D minimisation along the capsule's segment), and cheap lower bounds that let
// the checker skip pairs that cannot decide a verdict or a certified radius.
#pragma once

#include <memory>

#include "mesh.hpp"
#include "model.hpp"

namespace rcm {

enum class ShapeKind { sphere = 0, box = 1, capsule = 2, ellipsoid = 3, mesh = 4 };

// An obstacle fixed in the base frame. sizes: sphere (radius), box (half extents), capsule
// (radius, half length; axis = pose z), ellipsoid (semi-axes); a mesh has none: its triangles are
// in the base frame, pose.translation the centre of its bounding sphere.
struct Shape {
  ShapeKind kind = ShapeKind::sphere;
  Pose pose;
  Vec3 sizes = Vec3::Zero();
  double bounding_radius = 0.0;   // of a sphere around pose.translation holding the shape
  Mat3 to_unit;                   // ellipsoid: base-frame offsets -> unit-sphere coordinates
  std::shared_ptr<const Mesh> mesh;  // ShapeKind::mesh (shared by the checker's copies)

  static Shape make(ShapeKind kind, const Pose& pose, const Vec3& sizes);
  static Shape of_mesh(const Pose& pose, std::shared_ptr<const Mesh> mesh);
  Vec3 segment_a() const;  // capsule obstacles: their segment
  Vec3 segment_b() const;
};

// Squared distance between the segments a0-a1 and b0-b1.
double segment_segment_sq(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);
// Distance of x from the segment a-b.
double point_segment(const Vec3& x, const Vec3& a, const Vec3& b);

// Signed distance [m] of a capsule from a capsule / shape: negative when they overlap (its value
// then only says so: for box and ellipsoid it is minus the capsule radius, not a depth).
double capsule_capsule(const PlacedCapsule& first, const PlacedCapsule& second);
double capsule_shape(const PlacedCapsule& capsule, const Shape& shape);

// Lower bounds of the same distances: from bounding spheres, for a box from the capsule's centre,
// for an ellipsoid also from its unit-sphere frame (distances shrink at most by its smallest
// semi-axis there).
double capsule_capsule_bound(const PlacedCapsule& first, const PlacedCapsule& second);
// For a mesh: its box's or grid's bound when that reaches `needed`, or the grid's when it is at
// least a grid step (then within 2.25 steps of the exact: a lower bound to certify with),
// else its tree searched only until the distance is known to be at least max(needed, enough)
// (the exact distance when it is less).
double capsule_shape_bound(const PlacedCapsule& capsule, const Shape& shape, double needed = 0.0,
                           double enough = 0.0);

}  // namespace rcm
