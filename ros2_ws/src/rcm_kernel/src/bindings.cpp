// The Python module rcm_kernel._native: Model, Checker and their checks. Every call that works
// releases the GIL; inputs are copied and checked first.
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <memory>
#include <stdexcept>

#include "arrays.hpp"
#include "mesh_arrays.hpp"
#include "checker.hpp"
#include "projection.hpp"

namespace rcm::py {

using namespace nb::literals;

void bind_planning(nb::module_& m);     // bindings_planning.cpp
void bind_benchmarks(nb::module_& m);   // bench_distances.cpp

namespace {

Pose pose(const Array& rotation, const Array& translation, const char* name) {
  return {mat3(values(rotation, {3, 3}, name).data()), vec3(translation, name)};
}

Model make_model(const Array& joint_rotations, const Array& joint_translations, const Array& axes,
                 const Array& lower, const Array& upper, const Array& flange_rotation,
                 const Array& flange_translation, const Array& tip_translation,
                 const std::vector<int>& capsule_joints, const Array& capsule_rotations,
                 const Array& capsule_translations, const Array& capsule_sizes, double tool_length) {
  Model model;
  const std::vector<double> rotations = values(joint_rotations, {kJoints, 3, 3}, "joint_rotations");
  const std::vector<double> translations = values(joint_translations, {kJoints, 3}, "joint_translations");
  const std::vector<double> axis_values = values(axes, {kJoints, 3}, "axes");
  for (int k = 0; k < kJoints; ++k) {
    model.joint_placements[k] = {mat3(&rotations[9 * k]), Eigen::Map<const Vec3>(&translations[3 * k])};
    model.axes[k] = Eigen::Map<const Vec3>(&axis_values[3 * k]).normalized();
  }
  model.lower = configuration(lower, "lower");
  model.upper = configuration(upper, "upper");
  model.flange = pose(flange_rotation, flange_translation, "flange");
  model.tip.translation = vec3(tip_translation, "tip");
  const size_t count = capsule_joints.size();
  const std::vector<double> c_rot = values(capsule_rotations, {count, 3, 3}, "capsule_rotations");
  const std::vector<double> c_pos = values(capsule_translations, {count, 3}, "capsule_translations");
  const std::vector<double> c_size = values(capsule_sizes, {count, 2}, "capsule_sizes");
  for (size_t i = 0; i < count; ++i)
    model.capsules.push_back({capsule_joints[i], {mat3(&c_rot[9 * i]), Eigen::Map<const Vec3>(&c_pos[3 * i])},
                              c_size[2 * i], c_size[2 * i + 1]});
  if (!(tool_length > 0.0)) throw std::invalid_argument("tool_length must be positive");
  model.tool_length = tool_length;
  return model;
}

std::vector<Shape> make_shapes(const std::vector<int>& kinds, const Array& rotations,
                               const Array& translations, const Array& sizes,
                               const std::vector<Array>& mesh_vertices,
                               const std::vector<Array>& mesh_triangles) {
  const size_t count = kinds.size();
  const std::vector<double> rot = values(rotations, {count, 3, 3}, "shape_rotations");
  const std::vector<double> pos = values(translations, {count, 3}, "shape_translations");
  const std::vector<double> size = values(sizes, {count, 3}, "shape_sizes");
  std::vector<Shape> shapes;
  for (size_t i = 0; i < count; ++i) {
    if (kinds[i] < 0 || kinds[i] > 4) throw std::invalid_argument("unknown shape kind");
    const Pose pose{mat3(&rot[9 * i]), Eigen::Map<const Vec3>(&pos[3 * i])};
    if (kinds[i] == static_cast<int>(ShapeKind::mesh)) {
      if (i >= mesh_vertices.size() || i >= mesh_triangles.size())
        throw std::invalid_argument("a mesh shape needs its mesh_vertices and mesh_triangles");
      shapes.push_back(Shape::of_mesh(pose, make_mesh(mesh_vertices[i], mesh_triangles[i])));
      continue;
    }
    shapes.push_back(Shape::make(static_cast<ShapeKind>(kinds[i]), pose,
                                 Eigen::Map<const Vec3>(&size[3 * i])));
  }
  return shapes;
}

std::vector<VecQ> weight_rows(const Array& weights, size_t count, const char* name) {
  const std::vector<double> w = values(weights, {count, static_cast<size_t>(kJoints)}, name);
  std::vector<VecQ> rows(count);
  for (size_t i = 0; i < count; ++i) rows[i] = Eigen::Map<const VecQ>(&w[kJoints * i]);
  return rows;
}

std::vector<Row> make_rows(const std::vector<int>& kinds, const std::vector<double>& limits,
                           const Array& weights) {
  if (limits.size() != kinds.size()) throw std::invalid_argument("rows: their fields differ in length");
  const std::vector<VecQ> w = weight_rows(weights, kinds.size(), "row_weights");
  std::vector<Row> rows;
  for (size_t i = 0; i < kinds.size(); ++i) rows.push_back({kinds[i], limits[i], w[i]});
  return rows;
}

Checker make_checker(const Model& model, const Array& point, const Array& normal, double tolerance,
                     double safety_radius, double max_tilt, const std::vector<int>& row_kinds,
                     const std::vector<double>& row_limits, const Array& row_weights,
                     const std::vector<int>& pair_self, const std::vector<int>& pair_first,
                     const std::vector<int>& pair_second, const Array& pair_weights,
                     const std::vector<int>& shape_kinds, const Array& shape_rotations,
                     const Array& shape_translations, const Array& shape_sizes, int patient,
                     bool joint_limits, bool nodes_only, double min_edge_step,
                     const std::vector<Array>& mesh_vertices,
                     const std::vector<Array>& mesh_triangles) {
  const Constraint constraint{vec3(point, "point"), vec3(normal, "outward_normal"), tolerance,
                              safety_radius, max_tilt};
  if (pair_first.size() != pair_self.size() || pair_second.size() != pair_self.size())
    throw std::invalid_argument("pairs: their fields differ in length");
  std::vector<Row> rows = make_rows(row_kinds, row_limits, row_weights);
  const std::vector<VecQ> pw = weight_rows(pair_weights, pair_self.size(), "pair_weights");
  std::vector<Pair> pairs;
  for (size_t i = 0; i < pair_self.size(); ++i)
    pairs.push_back({pair_self[i] != 0, pair_first[i], pair_second[i], pw[i]});
  return Checker(model, constraint, std::move(rows), std::move(pairs),
                 make_shapes(shape_kinds, shape_rotations, shape_translations, shape_sizes,
                             mesh_vertices, mesh_triangles),
                 patient,
                 {joint_limits, nodes_only, min_edge_step});
}

nb::tuple measure(const Checker& checker, const Array& q_array) {
  const VecQ q = configuration(q_array);
  std::vector<double> values(checker.checks()), margins(checker.checks());
  {
    nb::gil_scoped_release release;
    checker.measure(q, values.data(), margins.data());
  }
  return nb::make_tuple(to_numpy(values, {values.size()}), to_numpy(margins, {margins.size()}));
}

Out is_valid_many(const Checker& checker, const Array& many) {
  const Path qs = path(many, "configurations");
  std::vector<double> valid(qs.size());
  {
    nb::gil_scoped_release release;
    for (size_t i = 0; i < qs.size(); ++i) valid[i] = checker.is_valid(qs[i]) ? 1.0 : 0.0;
  }
  return to_numpy(valid, {valid.size()});
}

void bind_checks(nb::module_& m) {
  nb::class_<Model>(m, "Model", "The robot's chain, frames and capsules (immutable).")
      .def(nb::new_([](const Array& jr, const Array& jt, const Array& axes, const Array& lower,
                       const Array& upper, const Array& fr, const Array& ft, const Array& tt,
                       const std::vector<int>& cj, const Array& cr, const Array& ct, const Array& cs,
                       double tool_length) {
             return make_model(jr, jt, axes, lower, upper, fr, ft, tt, cj, cr, ct, cs, tool_length);
           }),
           "joint_rotations"_a, "joint_translations"_a, "axes"_a, "lower"_a, "upper"_a,
           "flange_rotation"_a, "flange_translation"_a, "tip_translation"_a, "capsule_joints"_a,
           "capsule_rotations"_a, "capsule_translations"_a, "capsule_sizes"_a, "tool_length"_a)
      .def("tool", [](const Model& model, const Array& q_array) {
             Kinematics kin;
             kin.update(model, configuration(q_array), false);
             return nb::make_tuple(to_numpy(std::vector<double>(kin.flange.translation.data(),
                                                                kin.flange.translation.data() + 3), {3}),
                                   to_numpy(std::vector<double>(kin.tip.data(), kin.tip.data() + 3), {3}));
           }, "Tool base (flange) and needle tip positions [m] at q.")
      .def("tools", [](const Model& model, const Array& path_array) {
             const Path qs = path(path_array, "path");
             std::vector<double> bases(3 * qs.size()), tips(3 * qs.size());
             {
               nb::gil_scoped_release release;
               Kinematics kin;
               for (size_t i = 0; i < qs.size(); ++i) {
                 kin.update(model, qs[i], false);
                 Eigen::Map<Vec3>{&bases[3 * i]} = kin.flange.translation;
                 Eigen::Map<Vec3>{&tips[3 * i]} = kin.tip;
               }
             }
             return nb::make_tuple(to_numpy(bases, {qs.size(), 3}), to_numpy(tips, {qs.size(), 3}));
           }, "path"_a, "Tool bases and needle tips [m] of an (n, 7) path: two (n, 3) arrays.");

  nb::class_<Checker>(m, "Checker", "Every check of one problem (immutable, thread-safe).")
      .def(nb::new_(&make_checker), "model"_a, "point"_a, "outward_normal"_a, "tolerance"_a,
           "safety_radius"_a, "max_tilt"_a, "row_kinds"_a, "row_limits"_a, "row_weights"_a,
           "pair_self"_a, "pair_first"_a, "pair_second"_a, "pair_weights"_a, "shape_kinds"_a,
           "shape_rotations"_a, "shape_translations"_a, "shape_sizes"_a, "patient"_a,
           "joint_limits"_a, "nodes_only"_a, "min_edge_step"_a,
           "mesh_vertices"_a = std::vector<Array>(), "mesh_triangles"_a = std::vector<Array>())
      .def("with_port",
           [](const Checker& c, const Array& point, const Array& normal, double tolerance,
              double safety_radius, double max_tilt, const std::vector<int>& row_kinds,
              const std::vector<double>& row_limits, const Array& row_weights) {
             const Constraint constraint{vec3(point, "point"), vec3(normal, "outward_normal"),
                                         tolerance, safety_radius, max_tilt};
             return c.with_port(constraint, make_rows(row_kinds, row_limits, row_weights));
           },
           "point"_a, "outward_normal"_a, "tolerance"_a, "safety_radius"_a, "max_tilt"_a,
           "row_kinds"_a, "row_limits"_a, "row_weights"_a,
           "The same checks for another constraint and its rows (pairs and shapes shared).")
      .def_prop_ro("checks", &Checker::checks)
      .def("measure", &measure, "q"_a, "Values and margins of every row, then every pair.")
      .def("is_valid", [](const Checker& c, const Array& q_array) {
             const VecQ q = configuration(q_array);
             nb::gil_scoped_release release;
             return c.is_valid(q);
           }, "q"_a)
      .def("is_valid_many", &is_valid_many, "configurations"_a)
      .def("check_edge", [](const Checker& c, const Array& a, const Array& b) {
             const VecQ q0 = configuration(a), q1 = configuration(b);
             EdgeResult r;
             {
               nb::gil_scoped_release release;
               r = c.check_edge(q0, q1);
             }
             return nb::make_tuple(r.ok(), r.samples, r.fraction, static_cast<int>(r.status));
           }, "q0"_a, "q1"_a, "(ok, samples, fraction, status) of the certified edge check.");
}

void bind_projection(nb::module_& m) {
  m.def("rcm_residual_jacobian", [](const Checker& c, const Array& q_array) {
    const VecQ q = configuration(q_array);
    RcmJacobian jacobian;
    const Eigen::Vector2d r = rcm_residual(c.model(), q, c.constraint().point, &jacobian);
    const Eigen::Matrix<double, 2, kJoints, Eigen::RowMajor> rows = jacobian;
    return nb::make_tuple(to_numpy(std::vector<double>(r.data(), r.data() + 2), {2}),
                          to_numpy(std::vector<double>(rows.data(), rows.data() + 14), {2, kJoints}));
  }, "checker"_a, "q"_a);
  m.def("project", [](const Checker& c, const Array& q_array, double tolerance, int max_iterations,
                      double damping, double max_step) {
    const VecQ q = configuration(q_array);
    Projection p;
    {
      nb::gil_scoped_release release;
      p = project_to_rcm(c.model(), q, c.constraint().point, {tolerance, max_iterations, damping, max_step});
    }
    return nb::make_tuple(to_numpy(p.q), p.residual, p.iterations, p.converged);
  }, "checker"_a, "q"_a, "tolerance"_a = 1e-9, "max_iterations"_a = 30, "damping"_a = 1e-6,
     "max_step"_a = 0.5);
  m.def("track_tip", [](const Checker& c, const Array& q_array, const Array& target, const Array& anchor,
                        double tolerance, int iterations, double damping) {
    const VecQ q = configuration(q_array);
    const Vec3 t = vec3(target, "target"), a = vec3(anchor, "anchor");
    Tracked r;
    {
      nb::gil_scoped_release release;
      r = track_tip(c.model(), q, t, a, tolerance, iterations, damping);
    }
    return nb::make_tuple(to_numpy(r.q), r.residual);
  }, "checker"_a, "q"_a, "target"_a, "anchor"_a, "tolerance"_a, "iterations"_a, "damping"_a = 1e-10);
}

}  // namespace

}  // namespace rcm::py

NB_MODULE(_native, m) {
  using namespace rcm::py;
  m.doc() = "rcm_kernel: compiled checks, edges, projection and planning loops of rcm_planner";
  nb::list names;
  for (const char* name : rcm::kRowNames) names.append(name);
  m.attr("ROW_NAMES") = nb::tuple(names);
  m.attr("EDGE_STATUS") = nb::make_tuple("ok", "start_failed", "failed", "not_certified",
                                         "joint_limits", "end_invalid");
  bind_checks(m);
  bind_projection(m);
  bind_planning(m);
  bind_benchmarks(m);
}
