// rcm_kernel.time_distances: what each distance routine and lower bound costs, on random capsules
// around one shape of each kind (the figures behind the choices; the README says how to run it).
#include <nanobind/stl/string.h>

#include <chrono>

#include "arrays.hpp"
#include "distances.hpp"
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

}  // namespace

void bind_benchmarks(nb::module_& m) {
  m.def("time_distances", &time_distances, "count"_a = 100000,
        "{other shape: (ns per exact capsule distance, ns per lower bound)} on random capsules.");
}

}  // namespace rcm::py
