// Path post-processing (postprocess.py of the reference): shortcutting that keeps every check
// valid, densification onto the manifold, and the dense RCM error of a path (metrics.py).
#pragma once

#include "random.hpp"
#include "space.hpp"

namespace rcm {

struct ShortcutBudget {
  int attempts = 60;           // at most this many tries
  int max_failures = -1;       // in a row without a gain; -1 = twice the path's waypoints
  double time_limit = 1e300;   // s spent at most (the issue: about the search's time)
};

struct ShortcutStats {
  int attempts = 0;
  int gains = 0;
};

Path shortcut(const Space& space, Path path, Random& random, double step, const ShortcutBudget& budget,
              ShortcutStats* stats = nullptr);
Path densify(const Space& space, const Path& path, double max_gap);
// Max distance of the port from the tool segment along the piecewise-linear path, sampled so that
// no tool point moves more than `resolution` m between samples (bounded by `weights` m/rad).
double max_rcm_error(const Model& model, const Path& path, const Vec3& point, const VecQ& weights,
                     double resolution);

}  // namespace rcm
