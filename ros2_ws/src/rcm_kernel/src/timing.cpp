#include "timing.hpp"

#include <algorithm>
#include <cmath>

#include "toppra.hpp"

namespace rcm {

namespace {

constexpr int kSplineRefinements = 2;

// Waypoints as rows, parameterised by their arc length: with a normalised parameter, edges much
// shorter than the path get no usable grid.
ClampedSpline arc_length_spline(const Eigen::MatrixXd& points) {
  std::vector<double> arc{0.0};
  for (long i = 1; i < points.rows(); ++i) arc.push_back(arc.back() + (points.row(i) - points.row(i - 1)).norm());
  return ClampedSpline(std::move(arc), points);
}

// The timed spline sampled every `period` s (its first kJoints coordinates), starting at t0.
Trajectory sample(const ClampedSpline& spline, const Profile& profile, double period, double t0) {
  const size_t n = profile.s.size();
  std::vector<double> at(n, 0.0), speed(n);   // grid times and path speeds
  for (size_t i = 0; i < n; ++i) speed[i] = std::sqrt(profile.x[i]);
  for (size_t i = 0; i + 1 < n; ++i) {
    const double sum = speed[i] + speed[i + 1];
    if (!(sum > 0.0)) throw TimingError("the timed path stops between its ends");
    at[i + 1] = at[i] + 2.0 * (profile.s[i + 1] - profile.s[i]) / sum;   // constant sddot per interval
  }
  const double duration = at.back();
  if (!(duration / period < 1e7)) throw TimingError("the timed path has more than 1e7 points");
  const size_t count = std::max<size_t>(2, static_cast<size_t>(std::ceil(duration / period)) + 1);
  Trajectory out;
  Eigen::RowVectorXd value, first;
  size_t i = 0;
  for (size_t k = 0; k < count; ++k) {
    const double t = duration * static_cast<double>(k) / static_cast<double>(count - 1);
    while (i + 2 < n && at[i + 1] < t) ++i;
    const double tau = t - at[i], ds = profile.s[i + 1] - profile.s[i];
    const double u = (profile.x[i + 1] - profile.x[i]) / (2.0 * ds);
    const double s = std::min(profile.s[i + 1], profile.s[i] + speed[i] * tau + 0.5 * u * tau * tau);
    const double sdot = std::max(0.0, speed[i] + u * tau);
    spline.evaluate(k + 1 == count ? spline.end() : s, &value, &first, nullptr);
    out.times.push_back(t0 + t);
    out.positions.push_back(value.head<kJoints>().transpose());
    out.velocities.push_back((first.head<kJoints>() * (k + 1 == count ? 0.0 : sdot)).transpose());
  }
  return out;
}

Trajectory timed(const Eigen::MatrixXd& points, const Eigen::VectorXd& velocity,
                 const Eigen::VectorXd& acceleration, double period, double t0 = 0.0) {
  const ClampedSpline spline = arc_length_spline(points);
  return sample(spline, reachability_profile(spline, velocity, acceleration), period, t0);
}

bool edges_pass(const Trajectory& trajectory, const EdgeTest& edge_ok) {
  for (size_t k = 0; k + 1 < trajectory.positions.size(); ++k)
    if (!edge_ok(trajectory.positions[k], trajectory.positions[k + 1])) return false;
  return true;
}

Eigen::MatrixXd halved(const Eigen::MatrixXd& points) {   // midpoints inserted: on the straight edges
  Eigen::MatrixXd out(2 * points.rows() - 1, points.cols());
  for (long i = 0; i < points.rows(); ++i) {
    out.row(2 * i) = points.row(i);
    if (i + 1 < points.rows()) out.row(2 * i + 1) = (points.row(i) + points.row(i + 1)) / 2;
  }
  return out;
}

// Every straight edge timed on its own, from rest to rest: exactly the certified path.
Trajectory edge_by_edge(const Eigen::MatrixXd& points, const Eigen::VectorXd& velocity,
                        const Eigen::VectorXd& acceleration, double period) {
  Trajectory all;
  for (long e = 0; e + 1 < points.rows(); ++e) {
    const Trajectory piece = timed(points.middleRows(e, 2), velocity, acceleration, period,
                                   all.times.empty() ? 0.0 : all.times.back());
    const size_t skip = all.times.empty() ? 0 : 1;
    all.times.insert(all.times.end(), piece.times.begin() + skip, piece.times.end());
    all.positions.insert(all.positions.end(), piece.positions.begin() + skip, piece.positions.end());
    all.velocities.insert(all.velocities.end(), piece.velocities.begin() + skip, piece.velocities.end());
  }
  return all;
}

Vec3 tip_of(const Model& model, const VecQ& q) {
  Kinematics kin;
  kin.update(model, q, false);
  return kin.tip;
}

// Slowed down uniformly if the tip's speed between points (what linear interpolation executes)
// exceeds the limit: the arc-length coordinate bounds it only approximately near the ends.
void within_tip_speed(const Model& model, Trajectory& trajectory, double tip_speed) {
  if (tip_speed <= 0.0 || trajectory.times.size() < 2) return;
  double fastest = 0.0;
  Vec3 previous = tip_of(model, trajectory.positions[0]);
  for (size_t k = 1; k < trajectory.times.size(); ++k) {
    const Vec3 tip = tip_of(model, trajectory.positions[k]);
    fastest = std::max(fastest, (tip - previous).norm() / (trajectory.times[k] - trajectory.times[k - 1]));
    previous = tip;
  }
  const double factor = fastest / tip_speed;
  if (factor <= 1.0) return;
  for (double& t : trajectory.times) t *= factor;
  for (VecQ& v : trajectory.velocities) v /= factor;
}

}  // namespace

Trajectory time_parameterize(const Model& model, const Path& raw, const TimingLimits& limits,
                             const EdgeTest& edge_ok) {
  Path path{raw.front()};
  for (size_t i = 1; i < raw.size(); ++i)
    if ((raw[i] - path.back()).norm() > 1e-12) path.push_back(raw[i]);
  if (path.size() < 2) return {{0.0}, {path.front()}, {VecQ::Zero()}};
  const bool tip = limits.tip_speed > 0.0;
  const int dims = kJoints + (tip ? 1 : 0);
  Eigen::MatrixXd points(static_cast<long>(path.size()), dims);
  Eigen::VectorXd velocity(dims), acceleration(dims);
  velocity.head<kJoints>() = limits.velocity;
  acceleration.head<kJoints>() = limits.acceleration;
  for (size_t i = 0; i < path.size(); ++i) points.row(static_cast<long>(i)).head<kJoints>() = path[i].transpose();
  if (tip) {   // the tip's arc length rides along as a coordinate with the tip's limits
    velocity[kJoints] = limits.tip_speed;
    acceleration[kJoints] = limits.tip_acceleration;
    points(0, kJoints) = 0.0;
    for (size_t i = 1; i < path.size(); ++i)
      points(static_cast<long>(i), kJoints) = points(static_cast<long>(i) - 1, kJoints) +
                                              (tip_of(model, path[i]) - tip_of(model, path[i - 1])).norm();
  }
  Eigen::MatrixXd refined = points;
  for (int attempt = 0; attempt <= kSplineRefinements; ++attempt) {
    Trajectory smooth;
    try {
      smooth = timed(refined, velocity, acceleration, limits.period);
    } catch (const TimingError&) {   // then the edges one by one below
      break;
    }
    if (edges_pass(smooth, edge_ok)) {
      within_tip_speed(model, smooth, limits.tip_speed);
      return smooth;
    }
    refined = halved(refined);
  }
  Trajectory pieces = edge_by_edge(points, velocity, acceleration, limits.period);
  within_tip_speed(model, pieces, limits.tip_speed);
  return pieces;
}

}  // namespace rcm
