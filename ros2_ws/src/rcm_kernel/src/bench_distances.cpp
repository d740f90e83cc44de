// rcm_kernel.time_distances / time_mesh: what each distance routine and lower bound costs, on
// random capsules around one shape of each kind (the figures behind the choices; the README says
// how to run it); mesh_queries: a mesh's queries one by one, for the tests.
#include <nanobind/stl/string.h>

#include <chrono>
#include <memory>

#include "arrays.hpp"
#include "distances.hpp"
#include "mesh_arrays.hpp"
#include "random.hpp"

namespace rcm::py {

using namespace nb::literals;

namespace {

PlacedCapsule random_capsule(Random& random) {
  Vec3 centre, axis;
  for (int i = 0; i < 3; ++i) centre[i] = random.uniform(-0.6, 0.6), axis[i] = random.normal();
  const double half_length = random.uniform(0.04, 0.2);
  return {centre, axis.normalized() * half_length, half_length, random.uniform(0.005, 0.08)};
}

template <class Function>
double nanoseconds_per_call(const std::vector<PlacedCapsule>& capsules, Function&& function) {
  volatile double sink = 0.0;
  const auto started = std::chrono::steady_clock::now();
  for (const PlacedCapsule& capsule : capsules) sink = sink + function(capsule);
  const std::chrono::duration<double, std::nano> spent = std::chrono::steady_clock::now() - started;
  return spent.count() / static_cast<double>(capsules.size());
}

nb::dict time_distances(int count) {
  Random random(1);
  std::vector<PlacedCapsule> capsules;
  for (int i = 0; i < count; ++i) capsules.push_back(random_capsule(random));
  const Pose pose{Eigen::AngleAxisd(0.7, Vec3(0.3, -0.5, 0.8).normalized()).toRotationMatrix(),
                  Vec3(0.05, -0.02, 0.03)};
  const std::pair<const char*, Shape> shapes[] = {
      {"sphere", Shape::make(ShapeKind::sphere, pose, Vec3(0.2, 0.0, 0.0))},
      {"box", Shape::make(ShapeKind::box, pose, Vec3(0.3, 0.15, 0.1))},
      {"capsule", Shape::make(ShapeKind::capsule, pose, Vec3(0.05, 0.2, 0.0))},
      {"ellipsoid", Shape::make(ShapeKind::ellipsoid, pose, Vec3(0.25, 0.35, 0.2))}};
  nb::dict out;
  nb::gil_scoped_release release;
  const PlacedCapsule other = random_capsule(random);
  const double exact = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return capsule_capsule(c, other); });
  const double bound = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return capsule_capsule_bound(c, other); });
  std::vector<std::tuple<std::string, double, double>> rows{{"robot capsule", exact, bound}};
  for (const auto& [name, shape] : shapes)
    rows.emplace_back(name, nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return capsule_shape(c, shape); }),
                      nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return capsule_shape_bound(c, shape); }));
  nb::gil_scoped_acquire acquire;
  for (const auto& [name, exact_ns, bound_ns] : rows) out[name.c_str()] = nb::make_tuple(exact_ns, bound_ns);
  return out;
}

// A mesh shape about the mean of its vertices.
Shape mesh_shape(const Array& vertices, const Array& triangles) {
  const std::shared_ptr<const Mesh> mesh = make_mesh(vertices, triangles);
  const size_t n = rows_of(vertices, 3, "vertices");
  Vec3 centre = Vec3::Zero();
  for (size_t i = 0; i < n; ++i) centre += Eigen::Map<const Vec3>(vertices.data() + 3 * i) / static_cast<double>(n);
  return Shape::of_mesh({Mat3::Identity(), centre}, mesh);
}

// What a mesh's queries cost on random segments and points within 0.3 m of its centre: ns per
// exact capsule distance, per bounded one (needing 1 cm), per signed distance (exact, and its grid
// bound), per crossing.
nb::dict time_mesh(const Array& vertices, const Array& triangles, int count) {
  const Shape shape = mesh_shape(vertices, triangles);
  const Vec3 centre = shape.pose.translation;
  Random random(2);
  std::vector<PlacedCapsule> capsules;
  for (int i = 0; i < count; ++i) {
    PlacedCapsule c = random_capsule(random);
    c.centre = c.centre / 2.0 + centre;
    capsules.push_back(c);
  }
  nb::dict out;
  double exact, bounded, signed_ns, signed_bound_ns, crossing;
  {
    nb::gil_scoped_release release;
    exact = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return capsule_shape(c, shape); });
    bounded = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return capsule_shape_bound(c, shape, 0.01, 0.01); });
    signed_ns = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return shape.mesh->signed_distance(c.centre); });
    signed_bound_ns = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return shape.mesh->signed_distance_bound(c.centre); });
    bool leaving = false;
    crossing = nanoseconds_per_call(capsules, [&](const PlacedCapsule& c) { return shape.mesh->first_crossing(c.a(), c.b(), leaving); });
  }
  out["exact"] = exact, out["bounded"] = bounded, out["signed_distance"] = signed_ns;
  out["signed_distance_bound"] = signed_bound_ns, out["first_crossing"] = crossing;
  return out;
}

// Each of a mesh's queries and bounds at the given points (n, 3) and segments (m, 6): what the
// tests compare the fast bounds with the exact queries (and those with the reference) by.
nb::dict mesh_queries(const Array& vertices, const Array& triangles, const Array& points,
                      const Array& segments) {
  const Shape shape = mesh_shape(vertices, triangles);
  const Mesh& mesh = *shape.mesh;
  const size_t n = rows_of(points, 3, "points"), m = rows_of(segments, 6, "segments");
  std::vector<double> exact(n), bound(n), distance(m), grid(m), box(m), crossing(m);
  for (size_t i = 0; i < n; ++i) {
    const Vec3 x = Eigen::Map<const Vec3>(points.data() + 3 * i);
    exact[i] = mesh.signed_distance(x);
    bound[i] = mesh.signed_distance_bound(x);
  }
  for (size_t i = 0; i < m; ++i) {
    const Vec3 a = Eigen::Map<const Vec3>(segments.data() + 6 * i);
    const Vec3 b = Eigen::Map<const Vec3>(segments.data() + 6 * i + 3);
    distance[i] = mesh.segment_distance(a, b);
    grid[i] = mesh.grid_bound(a, b);
    box[i] = mesh.box_bound(a, b);
    bool leaving = false;
    crossing[i] = mesh.first_crossing(a, b, leaving);
  }
  nb::dict out;
  out["signed_distance"] = to_numpy(exact, {n}), out["signed_distance_bound"] = to_numpy(bound, {n});
  out["segment_distance"] = to_numpy(distance, {m}), out["grid_bound"] = to_numpy(grid, {m});
  out["box_bound"] = to_numpy(box, {m}), out["first_crossing"] = to_numpy(crossing, {m});
  out["grid_step"] = mesh.grid_step();
  return out;
}

}  // namespace

void bind_benchmarks(nb::module_& m) {
  m.def("time_mesh", &time_mesh, "vertices"_a, "triangles"_a, "count"_a = 10000,
        "ns per mesh query (exact and bounded capsule distance, signed distance and its bound, "
        "first crossing) "
        "on random capsules near the mesh's centre.");
  m.def("mesh_queries", &mesh_queries, "vertices"_a, "triangles"_a, "points"_a, "segments"_a,
        "{query: values} of a mesh at points (n, 3) (signed_distance and its grid bound) and "
        "segments (m, 6) (segment_distance, grid_bound, box_bound, first_crossing), and its "
        "grid_step.");
  m.def("time_distances", &time_distances, "count"_a = 100000,
        "{other shape: (ns per exact capsule distance, ns per lower bound)} on random capsules.");
}

}  // namespace rcm::py
