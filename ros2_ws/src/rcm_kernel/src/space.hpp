// The joint box and, when projecting, the RCM manifold inside it (planners.ConstrainedSpace of the
// reference): projection, steering and the projected walk with checked edges.
#pragma once

#include <optional>

#include "checker.hpp"
#include "projection.hpp"

namespace rcm {

double length(const Path& path, size_t first = 0, size_t last = SIZE_MAX);  // sum of edge norms

class Space {
 public:
  Space(const Checker& checker, bool projection) : checker_(checker), projection_(projection) {}

  const Checker& checker() const { return checker_; }
  const Model& model() const { return checker_.model(); }
  bool projecting() const { return projection_; }

  std::optional<VecQ> project(const VecQ& q) const;
  // A step of at most `step` rad from `from` towards `to`, then onto the manifold if projecting.
  std::optional<VecQ> steer(const VecQ& from, const VecQ& to, double step) const;
  // Configurations stepping from `from` towards `to` (projected when projecting), each joined to
  // the previous one by a checked edge, until `to` is reached (then it is the last one), progress
  // stops, or a step or edge fails. Appended to `out`.
  void walk(const VecQ& from, const VecQ& to, double step, Path& out) const;

 private:
  const Checker& checker_;
  bool projection_;
};

}  // namespace rcm
