#include "body.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rcm {

Body Body::of(const Shape& shape) {
  if (shape.kind == ShapeKind::mesh)
    return {false, shape.pose.translation, Mat3::Identity(), shape.mesh};
  Vec3 extents;
  switch (shape.kind) {
    case ShapeKind::sphere: extents = Vec3::Constant(shape.sizes[0]); break;
    case ShapeKind::box:
    case ShapeKind::ellipsoid: extents = shape.sizes; break;
    default: throw std::invalid_argument("a patient body must be a sphere, ellipsoid, box or mesh");
  }
  return {shape.kind == ShapeKind::box, shape.pose.translation,
          extents.cwiseInverse().asDiagonal() * shape.pose.rotation.transpose(), nullptr};
}

double Body::depth_value(const Vec3& x, bool bounded) const {
  if (mesh) return 1.0 + (bounded ? mesh->signed_distance_bound(x) : mesh->signed_distance(x));
  const Vec3 local = to_local * (x - centre);
  return is_box ? local.cwiseAbs().maxCoeff() : local.norm();
}

std::optional<Vec3> Body::entry(const Vec3& base, const Vec3& tip) const {
  if (mesh) {  // the base's side from the first crossing, or, crossing none, from the tip's
    bool leaving = false;
    const double t = mesh->first_crossing(base, tip, leaving);
    if (t < 0.0) return mesh->signed_distance(tip) <= 0.0 ? std::optional<Vec3>(base) : std::nullopt;
    return leaving ? base : Vec3(base + t * (tip - base));
  }
  const Vec3 origin = to_local * (base - centre);
  const Vec3 direction = to_local * (tip - base);
  double t = 0.0;
  if (is_box) {  // slabs: the entering parameter is the largest of the faces' entering ones
    double low = 0.0, high = 1.0;
    for (int i = 0; i < 3; ++i) {
      const double o = origin[i], d = direction[i];
      if (std::abs(d) < 1e-15) {
        if (std::abs(o) > 1.0) return std::nullopt;
        continue;
      }
      const double t0 = (-1.0 - o) / d, t1 = (1.0 - o) / d;
      low = std::max(low, std::min(t0, t1));
      high = std::min(high, std::max(t0, t1));
      if (low > high) return std::nullopt;
    }
    t = low;
  } else {
    const double a = direction.dot(direction), b = 2.0 * origin.dot(direction);
    const double c = origin.dot(origin) - 1.0;
    if (c <= 0.0) return base;   // the base is inside already
    const double discriminant = b * b - 4.0 * a * c;
    if (a == 0.0 || discriminant < 0.0) return std::nullopt;
    t = (-b - std::sqrt(discriminant)) / (2.0 * a);
    if (!(t >= 0.0 && t <= 1.0)) return std::nullopt;
  }
  return base + t * (tip - base);
}

}  // namespace rcm
