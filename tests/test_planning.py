"""Planners and the planning pipeline of rcm_planner.core (no ROS)."""

from dataclasses import replace

import numpy as np
import pytest

from rcm_planner.core import (
    PLANNER_NAMES,
    ErrorCode,
    PlannerSettings,
    PlanRequest,
    RcmConstraint,
    RcmPlanner,
    RobotModel,
    ValidityChecker,
    tool_geometry,
)

SEEDS = {"rrt": 2, "rrt_star": 2, "informed_rrt_star": 2, "rrt_connect": 1}


@pytest.fixture(scope="module")
def robot():
    return RobotModel()


@pytest.fixture(scope="module")
def planners(robot):
    strict = RcmPlanner(PlannerSettings.load(), robot)
    report = RcmPlanner(replace(PlannerSettings.load(), problem="seed_report", checks={}), robot)
    return {"seed_patient": strict, "seed_report": report}


def independent_max_rcm_error(robot, positions, point, per_edge=50):
    data = robot.create_data()
    worst = 0.0
    for q0, q1 in zip(positions[:-1], positions[1:]):
        for s in np.linspace(0.0, 1.0, per_edge):
            worst = max(worst, tool_geometry(*data.tool(q0 + s * (q1 - q0)), point).rcm_distance)
    return worst


@pytest.mark.parametrize("problem", ["seed_patient", "seed_report"])
@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_each_planner_solves_the_seed_problems(robot, planners, problem, name):
    planner = planners[problem]
    p = planner.problem
    result = planner.plan(PlanRequest(planner=name, start=p.start, goal=p.goal, seed=SEEDS[name]))
    assert result.success, result.message
    trajectory, metrics = result.trajectory, result.metrics
    positions = trajectory.positions
    # Starts at the start, ends in the goal region.
    np.testing.assert_allclose(positions[0], p.start, atol=1e-9)
    assert np.linalg.norm(positions[-1] - p.goal) <= p.goal_tolerance + 1e-9
    # Every executed edge passes the dense checks of a fresh checker.
    checker = ValidityChecker(robot, p.constraint, planner.checks)
    assert all(checker.check_edge(a, b).ok for a, b in zip(positions[:-1], positions[1:]))
    # Metrics agree with an independent recomputation.
    assert metrics.waypoints == len(positions)
    assert metrics.path_length == pytest.approx(
        np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1))
    )
    assert metrics.distance_to_goal == pytest.approx(
        np.linalg.norm(positions[-1] - p.goal), abs=1e-12
    )
    independent = independent_max_rcm_error(robot, positions, p.constraint.point)
    assert independent <= metrics.max_rcm_error + 1e-6
    assert metrics.max_rcm_error <= p.constraint.tolerance
    if name == "rrt_connect":
        assert metrics.distance_to_goal < 1e-9
        if problem == "seed_patient":  # seed_report's raw start itself is 10.8 mm off the RCM
            assert metrics.max_rcm_error < 1e-4


def test_trajectory_respects_the_limits_and_times_increase(robot, planners):
    planner = planners["seed_patient"]
    p = planner.problem
    trajectory = planner.plan(PlanRequest(start=p.start, goal=p.goal, seed=1)).trajectory
    assert np.all(np.diff(trajectory.times) > 0) and trajectory.times[0] == 0.0
    limit = robot.velocity_limit * planner.settings.velocity_scale
    assert np.all(np.abs(trajectory.velocities) <= limit * 1.01)
    np.testing.assert_allclose(trajectory.velocities[[0, -1]], 0.0, atol=1e-6)
    accelerations = np.diff(trajectory.velocities, axis=0) / np.diff(trajectory.times)[:, None]
    assert np.all(np.abs(accelerations) <= planner.settings.acceleration_limit * 1.05)


@pytest.mark.parametrize("name", ["rrt", "rrt_connect", "informed_rrt_star"])
def test_same_seed_same_plan(planners, name):
    planner = planners["seed_patient"]
    p = planner.problem
    first, second = (
        planner.plan(PlanRequest(planner=name, start=p.start, goal=p.goal, seed=7))
        for _ in range(2)
    )
    assert first.success and second.success
    np.testing.assert_array_equal(first.trajectory.positions, second.trajectory.positions)


def test_projection_option_puts_the_star_planners_on_the_manifold(robot):
    values = PlannerSettings.load().as_dict()
    values["planners"]["rrt_star"]["projection"] = True
    planner = RcmPlanner(PlannerSettings.from_dict(values), robot)
    p = planner.problem
    result = planner.plan(PlanRequest(planner="rrt_star", start=p.start, goal=p.goal, seed=3))
    assert result.success, result.message
    assert result.metrics.max_rcm_error < 1e-4


def test_iteration_limit_gives_no_solution_with_the_best_distance(planners):
    planner = planners["seed_patient"]
    p = planner.problem
    result = planner.plan(
        PlanRequest(planner="rrt", start=p.start, goal=p.goal, max_iterations=5, seed=1)
    )
    assert not result.success and result.code == ErrorCode.NO_SOLUTION
    assert (
        "max_iterations (5 iterations)" in result.message and "closest approach" in result.message
    )


def test_time_limit_gives_no_solution(planners):
    planner = planners["seed_patient"]
    p = planner.problem
    result = planner.plan(
        PlanRequest(
            planner="rrt_star",
            start=p.start,
            goal=p.goal,
            time_limit=0.01,
            max_iterations=100000,
            seed=1,
        )
    )
    assert result.code == ErrorCode.NO_SOLUTION and "time_limit" in result.message


def test_goal_tip_is_solved_by_ik_under_the_rcm(robot, planners):
    planner = planners["seed_patient"]
    p = planner.problem
    data = robot.create_data()
    target = data.tool(p.goal)[1]
    result = planner.plan(PlanRequest(start=p.start, goal_tip=target, seed=1))
    assert result.success, result.message
    base, tip = data.tool(result.trajectory.positions[-1])
    np.testing.assert_allclose(tip, target, atol=1e-5)
    assert tool_geometry(base, tip, p.constraint.point).rcm_distance < 1e-5


@pytest.mark.parametrize(
    "request_args, code, words",
    [
        ({"planner": "rrt_sharp"}, ErrorCode.UNKNOWN_PLANNER, "rrt_connect"),
        ({"start": np.zeros(6)}, ErrorCode.INVALID_START, "7 joint angles"),
        ({"start": np.full(7, np.nan)}, ErrorCode.INVALID_START, "finite"),
        ({"goal": np.zeros(8)}, ErrorCode.INVALID_GOAL, "7 joint angles"),
        ({"goal": [0, 0, 0, 0, 0, 0, 3.2]}, ErrorCode.INVALID_GOAL, "iiwa_joint_7"),
        ({"goal": np.zeros(7)}, ErrorCode.INVALID_GOAL, "rcm"),
        ({"start": "raw"}, ErrorCode.INVALID_START, "rcm: 0.0108"),
        ({"goal": None, "goal_tip": [2.0, 0.0, 0.0]}, ErrorCode.INVALID_GOAL, "needle is only"),
        ({"goal": None, "goal_tip": [np.inf, 0.0, 0.0]}, ErrorCode.INVALID_GOAL, "finite"),
        ({"step_size": -0.1}, ErrorCode.INVALID_REQUEST, "step_size"),
        ({"time_limit": 1e6}, ErrorCode.INVALID_REQUEST, "time_limit"),
        ({"goal_tolerance": float("nan")}, ErrorCode.INVALID_REQUEST, "goal_tolerance"),
        ({"max_iterations": 10**9}, ErrorCode.INVALID_REQUEST, "max_iterations"),
        ({"start": None}, ErrorCode.NO_JOINT_STATE, "joint state"),
    ],
)
def test_bad_requests_get_specific_codes(planners, request_args, code, words):
    planner = planners["seed_patient"]
    p = planner.problem
    args = {"start": p.start, "goal": p.goal, "seed": 1, **request_args}
    if isinstance(args["start"], str):
        args["start"] = p.start_raw
    result = planner.plan(PlanRequest(**args))
    assert not result.success and result.code == code, result.message
    assert words in result.message


def test_a_request_constraint_replaces_the_default(planners):
    planner = planners["seed_patient"]
    p = planner.problem
    loose = RcmConstraint(point=p.constraint.point, tolerance=0.02)
    result = planner.plan(
        PlanRequest(
            planner="rrt_connect", start=p.start_raw, goal=p.goal, constraint=loose, seed=1
        )
    )
    assert result.success, result.message


def test_execution_margin_keeps_plans_inside_the_tolerance_unless_the_start_is_not(
    robot, planners
):
    planner = planners["seed_patient"]
    margin, p = planner.settings.execution_margin, planner.problem
    tolerance = p.constraint.tolerance
    assert margin > 0.0
    result = planner.plan(PlanRequest(planner="rrt", start=p.start, goal=p.goal, seed=2))
    assert result.success, result.message
    assert (
        independent_max_rcm_error(robot, result.trajectory.positions, p.constraint.point)
        <= tolerance - margin
    )
    # A start between tolerance - margin and the tolerance is valid: the plan then keeps the
    # tolerance.
    checker = planner.checker()
    start = next(
        q
        for q in (p.start + s * (p.start_raw - p.start) for s in np.linspace(0, 1, 101))
        if tolerance - margin
        < tool_geometry(*robot.create_data().tool(q), p.constraint.point).rcm_distance
    )
    assert checker.check(start).ok, checker.check(start).message()
    result = planner.plan(PlanRequest(planner="rrt_connect", start=start, goal=p.goal, seed=1))
    assert result.success, result.message


@pytest.mark.parametrize(
    "change, words",
    [
        (
            lambda v: v["planners"]["rrt"].update(goal_bais=0.5),
            ["planners.rrt", "unknown ['goal_bais']"],
        ),
        (
            lambda v: v["planners"]["rrt_connect"].pop("max_step"),
            ["planners.rrt_connect", "missing ['max_step']"],
        ),
        (lambda v: v["planners"].pop("rrt"), ["planners must be exactly"]),
        (lambda v: v["planners"]["rrt"].update(goal_bias=1.0), ["goal_bias must be below 1"]),
        (
            lambda v: v["planners"]["rrt"].update(projection="yes"),
            ["projection must be true or false"],
        ),
        (
            lambda v: v.update(shortcut_atempts=3),
            ["unknown planner settings: ['shortcut_atempts']"],
        ),
        (lambda v: v.pop("time_limit"), ["missing ['time_limit']"]),
        (lambda v: v["checks"].update(orientaton=False), ["unknown checks: ['orientaton']"]),
    ],
    ids=[
        "misspelt",
        "missing",
        "planner missing",
        "bias",
        "bool",
        "node misspelt",
        "node missing",
        "checks",
    ],
)
def test_planner_settings_name_what_is_wrong(change, words):
    values = PlannerSettings.load().as_dict()
    change(values)
    with pytest.raises(ValueError) as error:
        PlannerSettings.from_dict(values)
    for word in words:
        assert word in str(error.value)


def test_a_default_iteration_count_is_no_reason_to_give_up_without_a_path(planners):
    """The seed planners go on past their max_iterations to the first solution (within the time
    limit), the star planners then improvement_iterations more; a max_iterations given by the
    request is a hard limit."""
    planner = planners["seed_patient"]
    p, settings = planner.problem, planner.settings.planners["rrt_star"]
    for seed in range(1, 9):
        result = planner.plan(PlanRequest(planner="rrt", start=p.start, goal=p.goal, seed=seed))
        assert result.success, result.message
        assert result.search.first_solution_iteration == result.search.iterations
    star = planner.plan(PlanRequest(planner="rrt_star", start=p.start, goal=p.goal, seed=2)).search
    assert star.first_solution_iteration > 0
    assert star.iterations == max(
        settings.max_iterations, star.first_solution_iteration + settings.improvement_iterations
    )
    capped = planner.plan(
        PlanRequest(planner="rrt_star", start=p.start, goal=p.goal, seed=2, max_iterations=400)
    ).search
    assert capped.iterations == 400
