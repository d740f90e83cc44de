"""The `rcm` command.

  rcm demo                 the main job: plan, execute in MuJoCo, record, report (out/demo/)
  rcm bringup              simulator + planner + recorder as processes; Ctrl-C stops all
  rcm selftest             kinematics cross-check and every check on the seed problems
  rcm check [--problem P] [--needle MODE] [--q Q1..Q7 | --deg D1..D7]   every check of one configuration
  rcm plan (--goal Q1..Q7 | --goal-deg D1..D7 | --goal-tip X Y Z) [options]   call the plan service
  rcm insert [--retract] [--goal ... | --goal-tip X Y Z] [options]   call the insertion service
  rcm bench [--problem P] [--trials N] [--quick]     planners over many seeds, offline
  rcm replay BAG / rcm inspect BAG / rcm bag repair PATH   recorded MCAP bags
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from . import bench, bringup, demo
from .core.checks import NEEDLE_MODES
from .bag.cli import add_bag_commands


def _print_report(title: str, report) -> None:
    print(f"{title}: {'VALID' if report.ok else 'INVALID'}")
    for value in report.values:
        print(f"  {'ok  ' if value.ok else 'FAIL'} {value}")


def self_test() -> int:
    """Load the robot and both seed problems, cross-check the kinematics, run every check."""
    import mujoco
    from iiwa_needle_description import mjcf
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
    print("\nself-test " + ("FAILED" if failed else "passed"))
    return 1 if failed else 0


def check_configuration(args) -> int:
    from dataclasses import replace
    from .core import RobotModel, ValidityChecker, load_problem
    problem = load_problem(args.problem)
    if args.q is not None:
        q = np.array(args.q)
    elif args.deg is not None:
        q = np.radians(args.deg)
    else:
        q = problem.start if args.needle == "through_port" or problem.home is None else problem.home
    checker = ValidityChecker(RobotModel(), problem.constraint, replace(problem.checks, needle=args.needle),
                              problem.obstacles)
    report = checker.check(q)
    _print_report(f"{problem.name} (needle {args.needle}), q = {np.round(q, 6).tolist()} rad", report)
    return 0 if report.ok else 1


def _print_plan(response) -> None:
    metrics = response.metrics
    print(f"{'success' if response.success else 'FAILED'} ({response.error_code.name}): {response.message}")
    if response.success:
        print(f"  planning time   {metrics.planning_time * 1e3:10.1f} ms")
        print(f"  iterations      {metrics.iterations:10d}")
        print(f"  nodes           {metrics.nodes:10d}")
        print(f"  path length     {metrics.path_length:10.4f} rad")
        print(f"  distance to goal{metrics.distance_to_goal:10.2e} rad")
        print(f"  max RCM error   {metrics.max_rcm_error * 1e3:10.4f} mm")
        print(f"  waypoints       {metrics.waypoints:10d}")
        last = response.trajectory.points[-1].time_from_start
        print(f"  duration        {last.sec + last.nanosec * 1e-9:10.2f} s")
        for name, start in zip(getattr(response, "phase_names", ()), getattr(response, "phase_starts", ())):
            print(f"  phase {name:<10}{start:10.2f} s")


def _with_client(command: str, wait: float, send) -> int:
    """Run send(client) against the running planner_node; print and map the outcome to an exit code."""
    import rclpy
    from .client import RcmPlannerClient
    rclpy.init()
    client = RcmPlannerClient(f"rcm_{command}_cli")
    try:
        if not client.wait_for_server(wait):
            print(f"rcm {command}: error: the planner's services are not available after {wait:g} s "
                  "(start the planner: rcm bringup, or ros2 run rcm_planner planner_node)", file=sys.stderr)
            return 3
        response = send(client)
        _print_plan(response)
        return 0 if response.success else 1
    except TimeoutError as error:
        print(f"rcm {command}: error: {error}", file=sys.stderr)
        return 3
    finally:
        client.destroy()
        rclpy.shutdown()


def _angles(rad, deg):
    return rad if rad is not None else (np.radians(deg).tolist() if deg else None)


def plan_command(args) -> int:
    return _with_client("plan", args.wait, lambda client: client.plan(
        goal=_angles(args.goal, args.goal_deg), goal_tip=args.goal_tip, start=_angles(args.start, args.start_deg),
        planner=args.planner, seed=args.seed, execute=args.execute, time_limit=args.time_limit,
        max_iterations=args.max_iterations, step_size=args.step_size, goal_tolerance=args.goal_tolerance))


def insert_command(args) -> int:
    return _with_client("insert", args.wait, lambda client: client.plan_insertion(
        start=_angles(args.start, args.start_deg), goal=_angles(args.goal, args.goal_deg), goal_tip=args.goal_tip,
        approach_distance=args.approach_distance, insertion_depth=args.depth, planner=args.planner,
        retract=args.retract, execute=args.execute, seed=args.seed, time_limit=args.time_limit))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rcm", description="RCM-constrained planning for the KUKA iiwa")
    commands = parser.add_subparsers(dest="command", required=True)
    demo.add_command(commands)
    bringup.add_command(commands)
    commands.add_parser("selftest", help="kinematics cross-check and every check on the seed problems"
                        ).set_defaults(handler=lambda args: self_test())
    check = commands.add_parser("check", help="run every check on one configuration")
    check.set_defaults(handler=check_configuration)
    check.add_argument("--problem", default="seed_strict", help="problem name or YAML path")
    check.add_argument("--needle", default="through_port", choices=NEEDLE_MODES,
                       help="through_port: under the RCM (default); outside: before insertion, the needle "
                       "clears the body; on_axis: the checks of the insertion line")
    where = check.add_mutually_exclusive_group()
    where.add_argument("--q", type=float, nargs=7, metavar="RAD", help="joint angles [rad]")
    where.add_argument("--deg", type=float, nargs=7, metavar="DEG", help="joint angles [deg]")
    plan = commands.add_parser("plan", help="plan (and optionally execute) with the running planner_node")
    plan.set_defaults(handler=plan_command)
    goal = plan.add_mutually_exclusive_group(required=True)
    goal.add_argument("--goal", type=float, nargs=7, metavar="RAD", help="goal joint angles [rad]")
    goal.add_argument("--goal-deg", type=float, nargs=7, metavar="DEG", help="goal joint angles [deg]")
    goal.add_argument("--goal-tip", type=float, nargs=3, metavar="M", help="needle-tip target [m], base frame")
    begin = plan.add_mutually_exclusive_group()
    begin.add_argument("--start", type=float, nargs=7, metavar="RAD", help="start [rad] (default: /joint_states)")
    begin.add_argument("--start-deg", type=float, nargs=7, metavar="DEG", help="start [deg]")
    plan.add_argument("--planner", default="", help="rrt, rrt_star, informed_rrt_star, rrt_connect (default)")
    plan.add_argument("--seed", type=int, default=0, help="random seed (0 = nondeterministic)")
    plan.add_argument("--time-limit", type=float, default=0.0, help="s (0 = node default)")
    plan.add_argument("--max-iterations", type=int, default=0, help="0 = planner default")
    plan.add_argument("--step-size", type=float, default=0.0, help="rad (0 = planner default)")
    plan.add_argument("--goal-tolerance", type=float, default=0.0, help="rad (0 = problem default)")
    plan.add_argument("--execute", action="store_true", help="execute on the simulator")
    plan.add_argument("--wait", type=float, default=10.0, help="s to wait for the service")
    insert = commands.add_parser("insert", help="insert the needle through the port from outside the body "
                                 "(or --retract), with the running planner_node")
    insert.set_defaults(handler=insert_command)
    target = insert.add_mutually_exclusive_group()
    target.add_argument("--goal", type=float, nargs=7, metavar="RAD",
                        help="then under the RCM to these joint angles [rad] (with --retract: free space to them)")
    target.add_argument("--goal-deg", type=float, nargs=7, metavar="DEG", help="the same in deg")
    target.add_argument("--goal-tip", type=float, nargs=3, metavar="M", help="then under the RCM to this tip "
                        "position [m], base frame")
    begin = insert.add_mutually_exclusive_group()
    begin.add_argument("--start", type=float, nargs=7, metavar="RAD", help="start [rad] (default: /joint_states)")
    begin.add_argument("--start-deg", type=float, nargs=7, metavar="DEG", help="start [deg]")
    insert.add_argument("--retract", action="store_true", help="retract out of the body instead")
    insert.add_argument("--approach-distance", type=float, default=0.0, help="m (0 = node default, 0.05)")
    insert.add_argument("--depth", type=float, default=0.0, help="insertion depth past the port, m "
                        "(0 = node default, 0.10)")
    insert.add_argument("--planner", default="", help="planner of the free-space phases (default rrt_connect)")
    insert.add_argument("--seed", type=int, default=0, help="random seed (0 = nondeterministic)")
    insert.add_argument("--time-limit", type=float, default=0.0, help="s (0 = node default)")
    insert.add_argument("--execute", action="store_true", help="execute on the simulator")
    insert.add_argument("--wait", type=float, default=10.0, help="s to wait for the service")
    bench.add_command(commands)
    add_bag_commands(commands)
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except (ValueError, FileNotFoundError) as error:
        print(f"rcm {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
