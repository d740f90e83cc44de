"""The `rcm` command.

  rcm demo                 the main job (for now: the kinematics and checks self-test)
  rcm check [--problem P] [--q Q1..Q7 | --deg D1..D7]   every check of one configuration
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def _print_report(title: str, report) -> None:
    print(f"{title}: {'VALID' if report.ok else 'INVALID'}")
    for value in report.values:
        print(f"  {'ok  ' if value.ok else 'FAIL'} {value}")


def self_test() -> int:
    """Load the robot and both seed problems, cross-check the kinematics, run every check."""
    import mujoco
    from iiwa_sim import mjcf
    from .core import RobotModel, ValidityChecker, load_problem, project_to_rcm, tool_geometry

    robot = RobotModel()
    print(f"robot: {robot.urdf_path} ({robot.nq} joints, needle {robot.tool_length:.3f} m)")
    model = mjcf.build_model()
    mj_data, data = mujoco.MjData(model), robot.create_data()
    rng = np.random.default_rng(1)
    worst = max(np.abs(np.subtract(mjcf.site_positions(model, mj_data, q), data.tool(q))).max()
                for q in rng.uniform(robot.lower, robot.upper, size=(200, robot.nq)))
    print(f"MuJoCo vs Pinocchio needle FK over 200 random configurations: max difference {worst:.2e} m")
    failed = worst > 1e-6
    for name in ("seed_report", "seed_strict"):
        problem = load_problem(name)
        checker = ValidityChecker(robot, problem.constraint, problem.checks, problem.obstacles)
        print(f"\nproblem {name}: RCM point {problem.constraint.point.tolist()} m, "
              f"tolerance {problem.constraint.tolerance * 1e3:.1f} mm, edges {problem.checks.edges}")
        for label, q in (("start", problem.start), ("goal", problem.goal)):
            report = checker.check(q)
            _print_report(f" {label}", report)
            failed |= not report.ok
        if problem.start_raw is not None and not np.allclose(problem.start_raw, problem.start):
            for label, raw in (("start", problem.start_raw), ("goal", problem.goal_raw)):
                distance = tool_geometry(*data.tool(raw), problem.constraint.point).rcm_distance
                projected = project_to_rcm(data, raw, problem.constraint.point)
                print(f" raw seed {label}: {distance * 1e3:.2f} mm off the RCM; projected in "
                      f"{projected.iterations} Gauss-Newton steps to {projected.residual:.1e} m")
        edge = checker.check_edge(problem.start, problem.goal)
        verdict = "valid" if edge.ok else f"invalid: {edge.reason} at {edge.fraction:.0%} of the way"
        if edge.failure is not None and not edge.failure.ok:
            verdict += f" ({edge.failure.message()})"
        print(f" straight joint-space line start -> goal ({edge.samples} samples): {verdict}")
    print("\nself-test " + ("FAILED" if failed else "passed") +
          ". The full demo (plan, execute in MuJoCo, record) comes with the planner and simulator.")
    return 1 if failed else 0


def check_configuration(args) -> int:
    from .core import RobotModel, ValidityChecker, load_problem
    problem = load_problem(args.problem)
    if args.q is not None:
        q = np.array(args.q)
    elif args.deg is not None:
        q = np.radians(args.deg)
    else:
        q = problem.start
    checker = ValidityChecker(RobotModel(), problem.constraint, problem.checks, problem.obstacles)
    report = checker.check(q)
    _print_report(f"{problem.name}, q = {np.round(q, 6).tolist()} rad", report)
    return 0 if report.ok else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rcm", description="RCM-constrained planning for the KUKA iiwa")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("demo", help="run the main job (for now: kinematics and checks self-test)")
    check = commands.add_parser("check", help="run every check on one configuration")
    check.add_argument("--problem", default="seed_strict", help="problem name or YAML path")
    where = check.add_mutually_exclusive_group()
    where.add_argument("--q", type=float, nargs=7, metavar="RAD", help="joint angles [rad]")
    where.add_argument("--deg", type=float, nargs=7, metavar="DEG", help="joint angles [deg]")
    args = parser.parse_args(argv)
    try:
        if args.command == "demo":
            return self_test()
        return check_configuration(args)
    except (ValueError, FileNotFoundError) as error:
        print(f"rcm {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
