#include "distances.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rcm {

namespace {

double clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }

// Where on the segment origin + t * direction (t in [0, 1]) the point x is nearest.
double nearest_fraction(const Vec3& x, const Vec3& origin, const Vec3& direction) {
  const double length_sq = direction.squaredNorm();
  return length_sq > 0.0 ? clamp01((x - origin).dot(direction) / length_sq) : 0.0;
}

// Segment-to-box distance, segment in box coordinates (p0 + t d), box half extents h. The squared
// distance g(t) is convex and piecewise quadratic: g'(t) is piecewise linear and non-decreasing,
// with kinks where a coordinate crosses a face plane; its zero is found exactly between kinks.
double segment_box(const Vec3& p0, const Vec3& d, const Vec3& h) {
  auto slope = [&](double t) {  // g'(t) / 2
    const Vec3 x = p0 + t * d;
    return (x - x.cwiseMax(-h).cwiseMin(h)).dot(d);
  };
  auto distance_at = [&](double t) {
    const Vec3 x = p0 + t * d;
    return (x - x.cwiseMax(-h).cwiseMin(h)).norm();
  };
  std::array<double, 8> knots{0.0, 1.0};
  int count = 2;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) continue;
    for (double face : {-h[i], h[i]}) {
      const double t = (face - p0[i]) / d[i];
      if (t > 0.0 && t < 1.0) knots[count++] = t;
    }
  }
  for (int i = 1; i < count; ++i)  // insertion sort of at most 8
    for (int j = i; j > 0 && knots[j - 1] > knots[j]; --j) std::swap(knots[j - 1], knots[j]);
  double low = knots[0], low_slope = slope(low);
  if (low_slope >= 0.0) return distance_at(low);
  for (int k = 1; k < count; ++k) {
    const double high = knots[k], high_slope = slope(high);
    if (high_slope >= 0.0) {  // g' is linear on [low, high]: its zero
      const double t = low + (high - low) * (-low_slope) / (high_slope - low_slope);
      return distance_at(std::min(high, std::max(low, t)));
    }
    low = high;
    low_slope = high_slope;
  }
  return distance_at(1.0);
}

// Nearest point of the ellipsoid sum (y_i / r_i)^2 = 1 to x (local frame, x outside): y_i =
// r_i^2 x_i / (r_i^2 + l) with l >= 0 the root of phi(l) = sum (r_i x_i / (r_i^2 + l))^2 = 1.
// Newton on 1 / sqrt(phi) - 1 (linear in l for a sphere), kept inside a shrinking bracket, from
// `l` (the last root: along a segment it moves little).
Vec3 ellipsoid_nearest(const Vec3& x, const Vec3& radii, double& l) {
  const Vec3 r2 = radii.cwiseProduct(radii);
  const Vec3 rx = radii.cwiseProduct(x);
  double low = 0.0, high = rx.norm();
  if (!(l >= low && l <= high)) l = 0.0;
  for (int iteration = 0; iteration < 60; ++iteration) {
    const Vec3 shifted = r2 + Vec3::Constant(l);
    const Vec3 w = rx.cwiseQuotient(shifted);
    const double phi = w.squaredNorm();
    const double dphi = -2.0 * w.cwiseProduct(w).cwiseQuotient(shifted).sum();
    const double value = 1.0 / std::sqrt(phi) - 1.0;
    if (value < 0.0) low = l; else high = l;
    if (std::abs(value) < 1e-15) break;
    const double derivative = -0.5 * dphi / (phi * std::sqrt(phi));
    double next = l - value / derivative;
    if (!(next > low && next < high)) next = 0.5 * (low + high);
    if (next == l) break;
    l = next;
  }
  return r2.cwiseProduct(x).cwiseQuotient(r2 + Vec3::Constant(l));
}

// Segment-to-ellipsoid distance, segment in the ellipsoid's frame and wholly outside it. The
// squared distance g(t) is convex and smooth outside: the zero of g'(t) = 2 (x - nearest) . d by
// Illinois regula falsi (bracketing, superlinear).
double segment_ellipsoid(const Vec3& p0, const Vec3& d, const Vec3& radii) {
  double root = 0.0;
  auto slope = [&](double t) {
    const Vec3 x = p0 + t * d;
    return (x - ellipsoid_nearest(x, radii, root)).dot(d);
  };
  auto distance_at = [&](double t) {
    const Vec3 x = p0 + t * d;
    return (x - ellipsoid_nearest(x, radii, root)).norm();
  };
  double a = 0.0, fa = slope(a);
  if (fa >= 0.0) return distance_at(a);
  double b = 1.0, fb = slope(b);
  if (fb <= 0.0) return distance_at(b);
  int side = 0;
  double t = a;
  // The distance is stationary in t at the minimum: t to 1e-10 gives it to far below 1e-9 m.
  for (int iteration = 0; iteration < 100 && b - a > 1e-13; ++iteration) {
    const double previous = t;
    t = (a * fb - b * fa) / (fb - fa);
    if (std::abs(t - previous) < 1e-10) break;
    const double ft = slope(t);
    if (ft == 0.0) break;
    if ((ft < 0.0) == (fa < 0.0)) {
      a = t, fa = ft;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = t, fb = ft;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  return distance_at(t);
}

}  // namespace

Shape Shape::make(ShapeKind kind, const Pose& pose, const Vec3& sizes) {
  Shape shape{kind, pose, sizes, 0.0, Mat3::Identity(), nullptr};
  switch (kind) {
    case ShapeKind::sphere: shape.bounding_radius = sizes[0]; break;
    case ShapeKind::box: shape.bounding_radius = sizes.norm(); break;
    case ShapeKind::capsule: shape.bounding_radius = sizes[0] + sizes[1]; break;
    case ShapeKind::ellipsoid:
      shape.bounding_radius = sizes.maxCoeff();
      shape.to_unit = sizes.cwiseInverse().asDiagonal() * pose.rotation.transpose();
      break;
    case ShapeKind::mesh: throw std::invalid_argument("a mesh shape is made by Shape::of_mesh");
  }
  return shape;
}

Shape Shape::of_mesh(const Pose& pose, std::shared_ptr<const Mesh> mesh) {
  Shape shape{ShapeKind::mesh, pose, Vec3::Zero(), 0.0, Mat3::Identity(), std::move(mesh)};
  shape.bounding_radius = shape.mesh->reach_from(pose.translation);
  return shape;
}

Vec3 Shape::segment_a() const { return pose.translation - pose.rotation.col(2) * sizes[1]; }
Vec3 Shape::segment_b() const { return pose.translation + pose.rotation.col(2) * sizes[1]; }

double segment_segment_sq(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  const Vec3 da = a1 - a0, db = b1 - b0, r = a0 - b0;
  const double aa = da.squaredNorm(), bb = db.squaredNorm(), ab = da.dot(db);
  const double ar = da.dot(r), br = db.dot(r);
  const double denominator = aa * bb - ab * ab;
  // Minimiser of |r + s da - t db|^2 over the unbounded lines, then clamped: s first, t for that
  // s, and s again when t had to be clamped (the standard sequence for the box [0, 1]^2).
  double s = denominator > 1e-14 * aa * bb ? clamp01((ab * br - ar * bb) / denominator) : 0.0;
  double t = (ab * s + br) / bb;
  if (t < 0.0) {
    t = 0.0;
    s = clamp01(-ar / aa);
  } else if (t > 1.0) {
    t = 1.0;
    s = clamp01((ab - ar) / aa);
  }
  return (r + s * da - t * db).squaredNorm();
}

double point_segment(const Vec3& x, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  return (a + nearest_fraction(x, a, d) * d - x).norm();
}

double capsule_capsule(const PlacedCapsule& first, const PlacedCapsule& second) {
  return std::sqrt(segment_segment_sq(first.a(), first.b(), second.a(), second.b())) -
         first.radius - second.radius;
}

double capsule_shape(const PlacedCapsule& capsule, const Shape& shape) {
  const Vec3 a = capsule.a(), b = capsule.b();
  switch (shape.kind) {
    case ShapeKind::sphere:
      return point_segment(shape.pose.translation, a, b) - capsule.radius - shape.sizes[0];
    case ShapeKind::capsule:
      return std::sqrt(segment_segment_sq(a, b, shape.segment_a(), shape.segment_b())) -
             capsule.radius - shape.sizes[0];
    case ShapeKind::box: {
      const Mat3 to_local = shape.pose.rotation.transpose();
      const double axis_distance =
          segment_box(to_local * (a - shape.pose.translation), to_local * (b - a), shape.sizes);
      return axis_distance > 0.0 ? axis_distance - capsule.radius : -capsule.radius;
    }
    case ShapeKind::mesh: {
      const double axis_distance = shape.mesh->segment_distance(a, b);
      return axis_distance > 0.0 ? axis_distance - capsule.radius : -capsule.radius;
    }
    case ShapeKind::ellipsoid: {
      const Vec3 unit_a = shape.to_unit * (a - shape.pose.translation);
      const Vec3 unit_d = shape.to_unit * (b - a);
      const double unit_distance = (unit_a + nearest_fraction(Vec3::Zero(), unit_a, unit_d) * unit_d).norm();
      if (unit_distance <= 1.0) return -capsule.radius;   // the axis enters the ellipsoid
      const Mat3 to_local = shape.pose.rotation.transpose();
      return segment_ellipsoid(to_local * (a - shape.pose.translation), to_local * (b - a),
                               shape.sizes) - capsule.radius;
    }
  }
  return 0.0;
}

double capsule_capsule_bound(const PlacedCapsule& first, const PlacedCapsule& second) {
  return (first.centre - second.centre).norm() - first.half_length - second.half_length -
         first.radius - second.radius;
}

double capsule_shape_bound(const PlacedCapsule& capsule, const Shape& shape, double needed,
                           double enough) {
  if (shape.kind == ShapeKind::mesh) {
    const double box = shape.mesh->box_bound(capsule.a(), capsule.b()) - capsule.radius;
    if (box >= needed) return box;
    const double grid = shape.mesh->grid_bound(capsule.a(), capsule.b()) - capsule.radius;
    if (grid >= needed || grid >= shape.mesh->grid_step()) return grid;
    const double axis = shape.mesh->segment_distance(
        capsule.a(), capsule.b(), std::max({0.0, needed, enough}) + capsule.radius);
    return axis > 0.0 ? axis - capsule.radius : -capsule.radius;
  }
  if (shape.kind == ShapeKind::box) {   // the capsule's centre from the box, less its reach
    const Vec3 local = shape.pose.rotation.transpose() * (capsule.centre - shape.pose.translation);
    return (local.cwiseAbs() - shape.sizes).cwiseMax(0.0).norm() - capsule.half_length - capsule.radius;
  }
  const double spheres = (capsule.centre - shape.pose.translation).norm() - capsule.half_length -
                         capsule.radius - shape.bounding_radius;
  if (shape.kind != ShapeKind::ellipsoid || spheres > 0.0) return spheres;
  // In unit-sphere coordinates the segment's distance from the unit ball, times the smallest
  // semi-axis, bounds the true distance from below.
  const Vec3 unit_a = shape.to_unit * (capsule.a() - shape.pose.translation);
  const Vec3 unit_d = shape.to_unit * (2.0 * capsule.half_axis);
  const double unit_distance = (unit_a + nearest_fraction(Vec3::Zero(), unit_a, unit_d) * unit_d).norm();
  return std::max(spheres, (unit_distance - 1.0) * shape.sizes.minCoeff() - capsule.radius);
}

}  // namespace rcm
