// Reachability analysis on a path's grid (Pham & Pham 2018, TOPP-RA): with x = sdot^2 and u = sddot,
// x(i+1) = x(i) + 2 ds u(i); joint limits are linear in (x, u) at each grid point. A backward pass
// computes the controllable sets (intervals of x from which the end is reached at rest), a forward
// pass takes the largest admissible u. Every set here is an interval of half-lines: exact, no LP.
#pragma once

#include "spline.hpp"

namespace rcm {

struct Profile {
  std::vector<double> s, x;   // grid and squared path speed (x = 0 at both ends)
};

// velocity, acceleration: per-coordinate limits (size spline.dims()).
Profile reachability_profile(const ClampedSpline& spline, const Eigen::VectorXd& velocity,
                             const Eigen::VectorXd& acceleration);

}  // namespace rcm
