#include "toppra.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "timing.hpp"

namespace rcm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kGridStep = 0.01;   // of arc length at most, and at least 100 grid intervals
constexpr int kPiecesPerKnot = 4;   // q''' jumps at knots: the limits' interior peaks shrink as 1 / pieces^2

// u >= c0 + c1 x (lower) or u <= c0 + c1 x (upper), from one coordinate's acceleration limit.
struct Line {
  double c0, c1;
  double at(double x) const { return c0 + c1 * x; }
};

struct Stage {
  double x_max;                    // velocity and zero-speed acceleration bounds on x
  std::vector<Line> lower, upper;  // bounds on u
};

// Adds the bounds on u of -a <= d u + dd x <= a per coordinate (x_max: where d ~ 0 it bounds x).
void add_limits(const Eigen::RowVectorXd& d, const Eigen::RowVectorXd& dd, const Eigen::VectorXd& acceleration,
                Stage& stage) {
  for (long j = 0; j < d.size(); ++j) {
    const double a = acceleration[j];
    if (std::abs(d[j]) > 1e-12) {
      const Line low{-a / d[j], -dd[j] / d[j]}, high{a / d[j], -dd[j] / d[j]};
      stage.lower.push_back(d[j] > 0 ? low : high);
      stage.upper.push_back(d[j] > 0 ? high : low);
    } else if (std::abs(dd[j]) > 0.0) {
      stage.x_max = std::min(stage.x_max, a / std::abs(dd[j]));
    }
  }
}

// The limits of grid interval [s, next]: velocity at s, acceleration with the interval's one u at
// its start, middle and end (x there = x + 2 (s' - s) u: TOPP-RA's interpolation scheme, and the
// middle because the spline's third derivative jumps at knots, which makes the limits quadratic
// inside an interval), so that the timed spline stays within its limits between grid points.
Stage stage_at(const ClampedSpline& spline, double s, double next, const Eigen::VectorXd& velocity,
               const Eigen::VectorXd& acceleration) {
  Eigen::RowVectorXd first, second;
  spline.evaluate(s, nullptr, &first, &second);
  Stage stage{kInf, {}, {}};
  for (int j = 0; j < spline.dims(); ++j)
    if (std::abs(first[j]) > 1e-12) stage.x_max = std::min(stage.x_max, std::pow(velocity[j] / first[j], 2));
  add_limits(first, second, acceleration, stage);
  for (double fraction : {0.5, 1.0}) {
    if (!(next > s)) break;
    const double along = fraction * (next - s);
    spline.evaluate(s + along, nullptr, &first, &second);
    add_limits(first + 2.0 * along * second, second, acceleration, stage);
  }
  return stage;
}

// Narrows [low, high] to where c0 + c1 x <= 0.
void keep_nonpositive(double c0, double c1, double& low, double& high) {
  if (c1 > 0.0) high = std::min(high, -c0 / c1);
  else if (c1 < 0.0) low = std::max(low, -c0 / c1);
  else if (c0 > 0.0) high = -kInf;
}

// The x at this stage from which some admissible u reaches [next_low, next_high] over ds.
std::pair<double, double> controllable(const Stage& stage, double ds, double next_low, double next_high) {
  double low = 0.0, high = stage.x_max;
  for (const Line& l : stage.lower) {
    for (const Line& h : stage.upper) keep_nonpositive(l.c0 - h.c0, l.c1 - h.c1, low, high);
    keep_nonpositive(l.c0 - next_high / (2 * ds), l.c1 + 1.0 / (2 * ds), low, high);   // l(x) <= (kmax - x) / 2ds
  }
  for (const Line& h : stage.upper)
    keep_nonpositive(next_low / (2 * ds) - h.c0, -1.0 / (2 * ds) - h.c1, low, high);   // (kmin - x) / 2ds <= h(x)
  return {low, high};
}

std::vector<double> grid(const ClampedSpline& spline) {
  const std::vector<double>& knots = spline.knots();
  const double step = std::min(kGridStep, spline.end() / 100.0);
  std::vector<double> s{knots.front()};
  for (size_t k = 0; k + 1 < knots.size(); ++k) {
    const int pieces = std::max(kPiecesPerKnot, static_cast<int>(std::ceil((knots[k + 1] - knots[k]) / step)));
    for (int p = 1; p <= pieces; ++p) s.push_back(knots[k] + (knots[k + 1] - knots[k]) * p / pieces);
  }
  return s;
}

}  // namespace

Profile reachability_profile(const ClampedSpline& spline, const Eigen::VectorXd& velocity,
                             const Eigen::VectorXd& acceleration) {
  Profile profile{grid(spline), {}};
  const size_t n = profile.s.size();
  std::vector<Stage> stages;
  stages.reserve(n);
  for (size_t i = 0; i < n; ++i)
    stages.push_back(stage_at(spline, profile.s[i], profile.s[std::min(i + 1, n - 1)], velocity, acceleration));
  std::vector<double> low(n, 0.0), high(n, 0.0);   // the end at rest: [0, 0]
  for (size_t i = n - 1; i-- > 0;) {
    std::tie(low[i], high[i]) = controllable(stages[i], profile.s[i + 1] - profile.s[i], low[i + 1], high[i + 1]);
    if (low[i] > high[i] + 1e-12) throw TimingError("no time parameterization within the limits");
    high[i] = std::max(high[i], low[i]);
  }
  if (low[0] > 0.0) throw TimingError("the path cannot start from rest within the limits");
  profile.x.assign(n, 0.0);
  for (size_t i = 0; i + 1 < n; ++i) {   // greedy: the largest u that stays controllable
    const double ds = profile.s[i + 1] - profile.s[i], x = profile.x[i];
    double u = (high[i + 1] - x) / (2 * ds);
    for (const Line& h : stages[i].upper) u = std::min(u, h.at(x));
    profile.x[i + 1] = std::min(high[i + 1], std::max(low[i + 1], x + 2 * ds * u));
  }
  profile.x[n - 1] = 0.0;
  return profile;
}

}  // namespace rcm
