// All checks of one problem, as the Python ValidityChecker describes them: scalar rows (ids in
// check_rows.ROW_KINDS order) then collision pairs, each a signed margin with per-joint motion
// bounds; joint limits; the certified edge check. Immutable after construction: shareable by threads.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "body.hpp"

namespace rcm {

// The scalar rows, in the order of rcm_planner.core.check_rows.ROW_KINDS (the row ids).
enum RowKind {
  kRcm, kRcmBetween, kOrientation, kMaxTilt, kSafetyTip, kSafetyBase, kTipInBody, kPortCrossing,
  kRowKinds
};
extern const char* const kRowNames[kRowKinds];

struct Constraint {
  Vec3 point = Vec3::Zero();
  Vec3 outward_normal = Vec3::Zero();
  double tolerance = 0.01;
  double safety_radius = 0.0;
  double max_tilt = 0.0;
};

struct Row {
  int kind;
  double limit;
  VecQ weights;
};

struct Pair {
  bool self_collision;  // second: a capsule (self_collision) or an obstacle
  int first, second;
  VecQ weights;
};

enum class EdgeStatus { ok = 0, start_failed = 1, failed = 2, not_certified = 3, joint_limits = 4,
                        end_invalid = 5 };

struct EdgeResult {
  EdgeStatus status;
  int samples;
  double fraction;   // where along the edge the check stopped (1 = whole edge)
  bool ok() const { return status == EdgeStatus::ok; }
};

struct CheckerOptions {
  bool joint_limits = true;
  bool nodes_only = false;       // edges: only the end configuration (the seed's way)
  double min_edge_step = 1e-3;   // fraction of the edge
};

class Checker {
 public:
  Checker(Model model, Constraint constraint, std::vector<Row> rows, std::vector<Pair> pairs,
          std::vector<Shape> shapes, int patient, CheckerOptions options);

  // The same checker for another constraint and its rows (the pairs and shapes do not depend on
  // it): what a request with its own port costs, a copy instead of a new checker.
  Checker with_port(const Constraint& constraint, std::vector<Row> rows) const;

  const Model& model() const { return model_; }
  const Constraint& constraint() const { return constraint_; }
  const CheckerOptions& options() const { return options_; }
  size_t checks() const { return rows_.size() + pairs_.size(); }

  bool within_limits(const VecQ& q) const;
  // Values and margins of every row, then every pair (exact distances).
  void measure(const VecQ& q, double* values, double* margins) const;
  bool is_valid(const VecQ& q) const;  // joint limits (when on) and every margin >= 0
  EdgeResult check_edge(const VecQ& q0, const VecQ& q1) const;

 private:
  struct Tool;
  Tool tool_state(const Kinematics& kin) const;
  // exact: the values themselves (measure); otherwise margins may be lower bounds of them (a
  // mesh body's depth from its grid), which is all verdicts and certified radii need.
  void evaluate_row(const Row& row, const Tool& tool, double& value, double& margin,
                    bool exact = false) const;
  double pair_distance(const Pair& pair, const Kinematics& kin) const;
  // A cheap lower bound (a mesh's: its grid's if that reaches `needed`, else its tree searched
  // until it is known to reach `enough`).
  // Whether the pair's bound below `needed` serves as its distance (a mesh's: exact or from the
  // grid); otherwise the exact distance is computed there.
  bool bound_serves(const Pair& pair) const;
  double pair_bound(const Pair& pair, const Kinematics& kin, double needed = 0.0,
                    double enough = 0.0) const;
  // Lower bounds of the pairs' distances met along one edge: at fraction at[k], pair k was at
  // least lower[k] away; it changes by at most its rate per unit fraction (the motion bound).
  struct PairMemory {
    std::vector<double> lower, at;
  };
  // min over checks of margin / rate at fraction s (q = q0 + s delta; rates: one per check), or -1
  // if a margin is negative. A pair whose remembered or cheap lower bound cannot lower that minimum
  // is not evaluated exactly: the minimum is the exact one all the same.
  double certified_radius(const VecQ& q, double s, const std::vector<double>& rates, PairMemory& memory) const;
  bool margins_ok(const VecQ& q) const;
  void check_port() const;  // the constraint's fields and the rows: throws std::invalid_argument
  EdgeResult explain_stall(const VecQ& q0, const VecQ& delta, double stalled_at, int samples) const;

  Model model_;
  Constraint constraint_;
  std::vector<Row> rows_;
  std::vector<Pair> pairs_;
  std::vector<Shape> shapes_;
  std::optional<Body> patient_;
  CheckerOptions options_;
};

}  // namespace rcm
