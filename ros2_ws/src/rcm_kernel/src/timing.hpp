// Time-optimal timing of a path within per-coordinate velocity and acceleration limits
// (postprocess.time_parameterize of the reference, which uses toppra): a clamped cubic spline
// through the waypoints parameterised by arc length, timed by reachability analysis (TOPP-RA:
// a backward pass of controllable sets, a greedy forward pass), sampled every `period` s. The
// sampled points' edges must pass the edge test, else the spline is refitted through halved edges
// (twice at most), else every straight edge is timed on its own from rest to rest.
#pragma once

#include <functional>
#include <stdexcept>

#include "model.hpp"

namespace rcm {

struct TimingError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Trajectory {
  std::vector<double> times;   // s, from 0
  Path positions;              // rad
  Path velocities;             // rad/s
};

using EdgeTest = std::function<bool(const VecQ&, const VecQ&)>;

struct TimingLimits {
  VecQ velocity, acceleration;   // rad/s, rad/s^2 per joint
  double period = 0.02;          // s
  double tip_speed = 0.0;        // m/s, 0 = no limit of the needle tip's speed
  double tip_acceleration = 0.05;
};

Trajectory time_parameterize(const Model& model, const Path& path, const TimingLimits& limits,
                             const EdgeTest& edge_ok);

}  // namespace rcm
