// The patient body (a convex sphere, ellipsoid or box, or a closed mesh): its gauge (< 1 inside, 1
// on the surface) and where a segment first enters it, as the port rows need them.
#pragma once

#include <optional>

#include "distances.hpp"

namespace rcm {

struct Body {
  bool is_box = false;
  Vec3 centre;
  Mat3 to_local;   // base-frame offsets -> body frame scaled so that the surface is the unit sphere/cube
  std::shared_ptr<const Mesh> mesh;  // a mesh body: gauge 1 + its signed distance [m]

  static Body of(const Shape& shape);
  // bounded: for a mesh, its gauge from signed_distance_bound (on the same side of 1 as the
  // exact gauge, and no farther from it).
  double depth_value(const Vec3& x, bool bounded = false) const;
  std::optional<Vec3> entry(const Vec3& base, const Vec3& tip) const;
};

}  // namespace rcm
