#include "checker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace rcm {

const char* const kRowNames[kRowKinds] = {"rcm", "rcm_between", "orientation", "max_tilt",
                                          "safety_tip", "safety_base", "tip_in_body",
                                          "port_crossing"};

// What the scalar rows of one configuration share (constraint.tool_geometry of the reference).
struct Checker::Tool {
  Vec3 base, tip;
  double rcm_distance, foot, base_distance, tip_distance, cos_inward;
};

Checker::Checker(Model model, Constraint constraint, std::vector<Row> rows, std::vector<Pair> pairs,
                 std::vector<Shape> shapes, int patient, CheckerOptions options)
    : model_(std::move(model)), constraint_(constraint), rows_(std::move(rows)),
      pairs_(std::move(pairs)), shapes_(std::move(shapes)), options_(options) {
  const int capsules = static_cast<int>(model_.capsules.size());
  if (capsules > kMaxCapsules) throw std::invalid_argument("too many capsules");
  for (const Capsule& c : model_.capsules)
    if (c.joint < 0 || c.joint > kJoints) throw std::invalid_argument("capsule joint out of range");
  for (const Pair& pair : pairs_) {
    const int seconds = pair.self_collision ? capsules : static_cast<int>(shapes_.size());
    if (pair.first < 0 || pair.first >= capsules || pair.second < 0 || pair.second >= seconds)
      throw std::invalid_argument("collision pair index out of range");
  }
  if (patient >= static_cast<int>(shapes_.size())) throw std::invalid_argument("patient index out of range");
  if (patient >= 0) patient_ = Body::of(shapes_[patient]);
  if (!(options_.min_edge_step >= 1e-9 && options_.min_edge_step <= 1.0))
    throw std::invalid_argument("min_edge_step must be in [1e-9, 1]");
  for (const Pair& pair : pairs_)
    if (!(pair.weights.array() >= 0.0).all()) throw std::invalid_argument("motion bounds must be >= 0");
  check_port();
}

Checker Checker::with_port(const Constraint& constraint, std::vector<Row> rows) const {
  Checker twin = *this;
  twin.constraint_ = constraint;
  twin.rows_ = std::move(rows);
  twin.check_port();
  return twin;
}

void Checker::check_port() const {
  for (const Row& row : rows_) {
    if (row.kind < 0 || row.kind >= kRowKinds) throw std::invalid_argument("unknown row id");
    if ((row.kind == kTipInBody || row.kind == kPortCrossing) && !patient_)
      throw std::invalid_argument("the port rows need a patient body");
    if (!(row.weights.array() >= 0.0).all()) throw std::invalid_argument("motion bounds must be >= 0");
  }
  const Constraint& c = constraint_;
  if (!c.point.allFinite() || !c.outward_normal.allFinite())
    throw std::invalid_argument("point and outward_normal must be finite");
  if (!(c.tolerance > 0.0) || !(c.safety_radius >= 0.0) || !(c.max_tilt >= 0.0) ||
      !std::isfinite(c.tolerance + c.safety_radius + c.max_tilt))
    throw std::invalid_argument("tolerance must be positive, safety_radius and max_tilt >= 0, all finite");
}

bool Checker::within_limits(const VecQ& q) const {
  return (q.array() >= model_.lower.array()).all() && (q.array() <= model_.upper.array()).all();
}

Checker::Tool Checker::tool_state(const Kinematics& kin) const {
  Tool t;
  t.base = kin.flange.translation;
  t.tip = kin.tip;
  const Vec3 along = t.tip - t.base;
  const double length = along.norm();
  const Vec3 axis = along / length;
  const Vec3 to_point = constraint_.point - t.base;
  const double foot_m = to_point.dot(axis);
  const double clamped = std::min(std::max(foot_m, 0.0), length);
  const Vec3 perpendicular = to_point - foot_m * axis;
  t.rcm_distance = std::sqrt(perpendicular.squaredNorm() + (foot_m - clamped) * (foot_m - clamped));
  t.foot = foot_m / length;
  t.base_distance = to_point.norm();
  t.tip_distance = (t.tip - constraint_.point).norm();
  t.cos_inward = std::max(-1.0, std::min(1.0, -axis.dot(constraint_.outward_normal)));
  return t;
}

void Checker::evaluate_row(const Row& row, const Tool& t, double& value, double& margin,
                           bool exact) const {
  const Constraint& c = constraint_;
  switch (row.kind) {
    case kRcm: value = t.rcm_distance; margin = c.tolerance - value; return;
    case kRcmBetween:
      value = t.foot;
      margin = model_.tool_length * std::min(t.foot, 1.0 - t.foot);
      return;
    case kOrientation: value = -t.cos_inward; margin = std::asin(t.cos_inward); return;
    case kMaxTilt: value = std::acos(t.cos_inward); margin = c.max_tilt - value; return;
    case kSafetyTip: value = t.tip_distance; margin = c.safety_radius - value; return;
    case kSafetyBase: value = t.base_distance; margin = value - c.safety_radius; return;
    case kTipInBody: value = patient_->depth_value(t.tip, !exact); margin = 1.0 - value; return;
    case kPortCrossing: {
      const std::optional<Vec3> entry = patient_->entry(t.base, t.tip);
      if (!entry) {  // the needle does not reach into the body: as far from valid as the tolerance
        value = std::numeric_limits<double>::infinity();
        margin = -c.tolerance;
        return;
      }
      value = (*entry - c.point).norm();
      margin = c.tolerance - value;
      return;
    }
  }
}

double Checker::pair_distance(const Pair& pair, const Kinematics& kin) const {
  const PlacedCapsule& first = kin.capsules[pair.first];
  return pair.self_collision ? capsule_capsule(first, kin.capsules[pair.second])
                             : capsule_shape(first, shapes_[pair.second]);
}

bool Checker::bound_serves(const Pair& pair) const {
  return !pair.self_collision && shapes_[pair.second].kind == ShapeKind::mesh;
}

double Checker::pair_bound(const Pair& pair, const Kinematics& kin, double needed,
                           double enough) const {
  const PlacedCapsule& first = kin.capsules[pair.first];
  return pair.self_collision ? capsule_capsule_bound(first, kin.capsules[pair.second])
                             : capsule_shape_bound(first, shapes_[pair.second], needed, enough);
}

void Checker::measure(const VecQ& q, double* values, double* margins) const {
  Kinematics kin;
  kin.update(model_, q, !pairs_.empty());
  size_t k = 0;
  if (!rows_.empty()) {
    const Tool tool = tool_state(kin);
    for (const Row& row : rows_) evaluate_row(row, tool, values[k], margins[k], true), ++k;
  }
  for (const Pair& pair : pairs_) values[k] = margins[k] = pair_distance(pair, kin), ++k;
}

bool Checker::margins_ok(const VecQ& q) const {
  Kinematics kin;
  kin.update(model_, q, !pairs_.empty());
  if (!rows_.empty()) {
    const Tool tool = tool_state(kin);
    double value, margin;
    for (const Row& row : rows_) {
      evaluate_row(row, tool, value, margin);
      if (margin < 0.0) return false;
    }
  }
  for (const Pair& pair : pairs_)
    if (pair_bound(pair, kin) < 0.0 && (bound_serves(pair) || pair_distance(pair, kin) < 0.0))
      return false;
  return true;
}

bool Checker::is_valid(const VecQ& q) const {
  if (options_.joint_limits && !within_limits(q)) return false;
  return margins_ok(q);
}

double Checker::certified_radius(const VecQ& q, double s, const std::vector<double>& rates,
                                 PairMemory& memory) const {
  Kinematics kin;
  kin.update(model_, q, !pairs_.empty());
  double best = std::numeric_limits<double>::infinity();
  size_t k = 0;
  if (!rows_.empty()) {
    const Tool tool = tool_state(kin);
    double value, margin;
    for (const Row& row : rows_) {
      evaluate_row(row, tool, value, margin);
      if (margin < 0.0) return -1.0;
      best = std::min(best, margin / rates[k++]);
    }
  }
  for (size_t p = 0; p < pairs_.size(); ++p) {
    const double rate = rates[k++];
    // A pair no closer than best * rate has margin / rate >= best: it cannot lower the minimum.
    const double clearance = best * rate;
    if (memory.lower[p] - rate * std::abs(s - memory.at[p]) >= clearance) continue;
    // A mesh's grid bound when it clears; otherwise its tree is searched on to what the rest of
    // the edge needs, so that it needs no new search on this edge while the others keep the radius.
    double distance = pair_bound(pairs_[p], kin, clearance, clearance + rate * (1.0 - s));
    if (distance < clearance) {
      if (!bound_serves(pairs_[p])) distance = pair_distance(pairs_[p], kin);
      if (distance < 0.0) return -1.0;
      best = std::min(best, distance / rate);
    }
    memory.lower[p] = distance;
    memory.at[p] = s;
  }
  return best;
}

}  // namespace rcm
