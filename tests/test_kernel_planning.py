"""The kernel's planning loops and post-processing (core.native) re-verified by the Python
reference: every planner's path certified edge by edge, trajectories within the limits and
certified, durations near toppra's, the insertion line equal to the reference's."""

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

import rcm_kernel
from rcm_planner.core import (
    PLANNER_NAMES,
    PlannerSettings,
    RcmPlanner,
    RobotModel,
    ValidityChecker,
    load_problem,
    native,
)
from rcm_planner.core.ik import solve_tip_ik
from rcm_planner.core.insertion_line import LineChecker, StraightLines
from rcm_planner.core.metrics import path_length
from rcm_planner.core.postprocess import densify, time_parameterize
from rcm_planner.core.search import PlanningTask
from rcm_planner.core.space import ConstrainedSpace

ROBOT = RobotModel()
SETTINGS = replace(PlannerSettings.load(), problem="seed_patient")
VELOCITY = ROBOT.velocity_limit * SETTINGS.velocity_scale
ACCELERATION = np.full(7, SETTINGS.acceleration_limit)
PERIOD = SETTINGS.trajectory_period
# Limits hold at the grid of the timing; between grid points and in finite differences of the
# sampled points they may be exceeded by a little.
LIMIT_SLACK = 1.02


@pytest.fixture(scope="module", params=["seed_strict", "seed_patient"])
def problem(request):
    problem = load_problem(request.param)
    checker = ValidityChecker(ROBOT, problem.constraint, problem.checks, problem.obstacles)
    return problem, checker, native.NativeChecker.from_checker(checker)


def make_task(problem, name="rrt", seed=1, **changes) -> PlanningTask:
    """The task a request with defaults makes (RcmPlanner._task): the planner's settings."""
    settings = SETTINGS.planners[name]
    values = {
        "start": problem.start,
        "goal": problem.goal,
        "goal_tolerance": problem.goal_tolerance,
        "max_iterations": settings.max_iterations,
        "time_limit": 5.0,
        "step": settings.max_step,
        "seed": seed,
        "until_solved": True,
    }
    return PlanningTask(**{**values, **changes})


def assert_certified(checker, path, what):
    for k, (q0, q1) in enumerate(zip(path[:-1], path[1:])):
        report = checker.check_edge(q0, q1)
        assert report.ok, (
            f"{what}: edge {k}: {report.reason}: {report.failure and report.failure.message()}"
        )


def assert_within_limits(trajectory):
    times, positions, velocities = trajectory.times, trajectory.positions, trajectory.velocities
    dt = np.diff(times)
    assert np.all(dt > 0)
    assert np.max(np.abs(np.diff(positions, axis=0)) / dt[:, None] / VELOCITY) <= LIMIT_SLACK
    assert np.max(np.abs(velocities) / VELOCITY) <= LIMIT_SLACK
    assert np.max(np.abs(np.diff(velocities, axis=0)) / dt[:, None] / ACCELERATION) <= LIMIT_SLACK
    np.testing.assert_array_equal(velocities[[0, -1]], 0.0)


@pytest.mark.parametrize("name", PLANNER_NAMES)
def test_every_planner_path_and_trajectory_is_certified_by_the_reference(problem, name):
    problem, checker, kernel = problem
    settings = SETTINGS.planners[name]
    for seed in (1, 2):
        task = make_task(problem, name, seed)
        plan = native.plan_path(
            kernel,
            name,
            task,
            settings,
            projection=settings.projection,
            velocity_limit=VELOCITY,
            acceleration_limit=ACCELERATION,
            period=PERIOD,
        )
        search = plan.search
        assert search.solved, (name, seed, search.status)
        assert search.first_solution_iteration >= 0 and search.time_to_first_solution >= 0
        if name in ("rrt_star", "informed_rrt_star"):
            assert search.iterations == max(
                settings.max_iterations,
                search.first_solution_iteration + settings.improvement_iterations,
            )
            assert (
                search.first_solution_cost
                >= path_length(search.path)
                + np.linalg.norm(search.path[-1] - problem.goal)
                - 1e-12
            )
        np.testing.assert_array_equal(search.path[0], problem.start)
        assert np.linalg.norm(search.path[-1] - problem.goal) <= problem.goal_tolerance
        assert_certified(checker, search.path, f"{name} search")
        trajectory = plan.trajectory
        assert_certified(checker, trajectory.positions, f"{name} trajectory")
        assert_within_limits(trajectory)
        np.testing.assert_array_equal(trajectory.positions[0], problem.start)
        assert set(plan.phases) == {"search", "shortcut", "densify", "timing"}


def test_the_same_seed_gives_the_same_plan(problem):
    problem, _, kernel = problem
    task = make_task(problem, seed=5)
    first, second = (
        native.search(kernel, "rrt", task, SETTINGS.planners["rrt"], projection=False)
        for _ in range(2)
    )
    np.testing.assert_array_equal(first.path, second.path)
    assert (
        rcm_kernel.Random(7).uniform()
        == rcm_kernel.Random(7).uniform()
        != rcm_kernel.Random(8).uniform()
    )


def test_shortcut_and_densify_keep_every_edge_certified(problem):
    problem, checker, kernel = problem
    found = native.search(
        kernel, "rrt", make_task(problem, seed=3), SETTINGS.planners["rrt"], projection=False
    )
    random = rcm_kernel.Random(3)
    for projection in (False, True):
        shorter = native.shortcut(
            kernel, found.path, random, projection=projection, step=0.15, attempts=60
        )
        assert (
            native.max_rcm_error(kernel, shorter, problem.constraint.point)
            <= problem.constraint.tolerance
        )
        assert_certified(checker, shorter, "shortcut")
        assert (
            np.sum(np.linalg.norm(np.diff(shorter, axis=0), axis=1))
            <= np.sum(np.linalg.norm(np.diff(found.path, axis=0), axis=1)) + 1e-12
        )
        dense = native.densify(kernel, shorter, 0.05, projection=projection)
        assert_certified(checker, dense, "densify")
        # projected points move off the subdivision by a little
        assert np.max(np.linalg.norm(np.diff(dense, axis=0), axis=1)) <= 0.05 * (
            1.01 if projection else 1 + 1e-9
        )
        if not projection:  # the reference's densify is the same subdivision
            reference = densify(ConstrainedSpace(checker, False), shorter, 0.05)
            np.testing.assert_allclose(dense, reference, rtol=0, atol=1e-12)


def test_dense_rcm_error_and_walk_match_the_reference(problem):
    from rcm_planner.core.metrics import max_rcm_error

    problem, checker, kernel = problem
    path = np.array([problem.start, (problem.start + problem.goal) / 2 + 0.01, problem.goal])
    reference = max_rcm_error(ROBOT.create_data(), path, problem.constraint.point)
    assert native.max_rcm_error(kernel, path, problem.constraint.point) == pytest.approx(
        reference, abs=1e-12
    )
    space = ConstrainedSpace(checker, projection=True)
    walked = list(space.walk(problem.start, problem.goal, 0.15))
    kernel_walk = native.walk(kernel, problem.start, problem.goal, 0.15, projection=True)
    np.testing.assert_allclose(kernel_walk, np.array(walked), rtol=0, atol=1e-9)


def test_durations_are_near_toppras(problem):
    problem, checker, kernel = problem
    for name in ("rrt_connect", "rrt"):
        task = make_task(problem, name, seed=2)
        plan = native.plan_path(
            kernel,
            name,
            task,
            SETTINGS.planners[name],
            projection=name == "rrt_connect",
            velocity_limit=VELOCITY,
            acceleration_limit=ACCELERATION,
            period=PERIOD,
        )
        path = native.densify(
            kernel, plan.search.path, SETTINGS.densify_gap, projection=name == "rrt_connect"
        )
        reference = time_parameterize(
            ConstrainedSpace(checker, name == "rrt_connect"), path, VELOCITY, ACCELERATION, PERIOD
        )
        kernel_trajectory = native.time_parameterize(kernel, path, VELOCITY, ACCELERATION, PERIOD)
        assert 0.8 * reference.duration <= kernel_trajectory.duration <= 1.3 * reference.duration
        assert_certified(checker, kernel_trajectory.positions, f"{name} timing")


def test_tip_speed_limit_is_kept():
    problem = load_problem("seed_strict")
    checker = ValidityChecker(ROBOT, problem.constraint, problem.checks)
    kernel = native.NativeChecker.from_checker(checker)
    path = native.densify(kernel, np.array([problem.start, problem.goal]), 0.05, projection=True)
    trajectory = native.time_parameterize(
        kernel, path, VELOCITY, ACCELERATION, PERIOD, tip_speed=0.01, tip_acceleration=0.02
    )
    data = ROBOT.create_data()
    tips = np.array([data.tool(q)[1] for q in trajectory.positions])
    assert (
        np.max(np.linalg.norm(np.diff(tips, axis=0), axis=1) / np.diff(trajectory.times))
        <= 0.01 + 1e-9
    )


def test_insertion_line_matches_the_reference():
    planner = RcmPlanner(replace(SETTINGS, kernel="python"))
    constraint = planner.default_constraint
    checkers = {
        mode: planner.checker(constraint, mode) for mode in ("through_port", "outside", "on_axis")
    }
    axis = -constraint.outward_normal
    approach, depth, step = SETTINGS.approach_distance, 0.03, SETTINGS.insertion_step
    ik = solve_tip_ik(
        checkers["outside"],
        constraint.point - approach * axis,
        [planner.problem.home],
        np.random.default_rng(1),
        random_restarts=8,
    )
    assert ik.q is not None, ik.reason
    reference = StraightLines(ROBOT, checkers, step).line(
        ik.q, constraint.point, axis, -approach, depth
    )
    line = native.LineCheck(
        native.NativeChecker.from_checker(checkers["on_axis"]),
        native.NativeChecker.from_checker(checkers["through_port"]),
        constraint.point,
        axis,
        0.5 * step,
    )
    result = native.insertion_line(line, ik.q, -approach, depth, step)
    assert result.failure == "" and result.path.shape == reference.shape
    np.testing.assert_allclose(result.path, reference, rtol=0, atol=1e-9)
    too_deep = native.insertion_line(line, ik.q, -approach, 0.4, step)  # the safety sphere ends it
    assert too_deep.failure in ("configuration", "edge", "tracking") and too_deep.failed_step > 0
    line_checker = LineChecker(
        checkers["on_axis"], checkers["through_port"], constraint.point, axis, 0.5 * step
    )
    timed = native.time_parameterize(
        line,
        reference,
        VELOCITY,
        ACCELERATION,
        PERIOD,
        tip_speed=SETTINGS.insertion_speed,
        tip_acceleration=SETTINGS.insertion_acceleration,
    )
    for q0, q1 in zip(timed.positions[:-1], timed.positions[1:]):
        assert line_checker.check_edge(q0, q1).ok
    assert math.isclose(
        timed.duration, (approach + depth) / SETTINGS.insertion_speed, rel_tol=0.25
    )


def test_planning_inputs_are_checked():
    problem = load_problem("seed_strict")
    kernel = native.NativeChecker.from_checker(
        ValidityChecker(ROBOT, problem.constraint, problem.checks)
    )
    task = make_task(problem, "rrt_connect", start=np.zeros(6))
    connect = SETTINGS.planners["rrt_connect"]
    with pytest.raises(ValueError, match=r"7 joint angles, got shape \(6,\)"):
        native.search(kernel, "rrt_connect", task, connect, projection=True)
    with pytest.raises(ValueError, match="unknown planner"):
        native.search(kernel, "prm", make_task(problem), connect, projection=True)
    with pytest.raises(ValueError, match="path"):
        native.densify(kernel, np.zeros((3, 6)), 0.05, projection=False)
    with pytest.raises(ValueError, match="finite"):
        native.time_parameterize(kernel, np.full((2, 7), np.nan), VELOCITY, ACCELERATION, PERIOD)
    with pytest.raises(ValueError):
        rcm_kernel.time_parameterize(
            kernel.native, np.zeros((2, 7)), VELOCITY[:6], ACCELERATION, PERIOD
        )


def test_concurrent_searches_give_the_same_paths():
    problem = load_problem("seed_patient")
    checker = ValidityChecker(ROBOT, problem.constraint, problem.checks, problem.obstacles)
    kernel = native.NativeChecker.from_checker(checker)

    def plan(seed):
        return {
            name: native.search(
                kernel,
                name,
                make_task(problem, name, seed),
                SETTINGS.planners[name],
                projection=name == "rrt_connect",
            ).path.tolist()
            for name in ("rrt_connect", "rrt")
        }

    sequential = [plan(seed) for seed in range(1, 5)]
    with ThreadPoolExecutor(4) as pool:
        assert list(pool.map(plan, range(1, 5))) == sequential


@pytest.mark.parametrize(
    "call",
    [
        lambda k, p: rcm_kernel.walk(k, True, p.start, p.goal, math.nan),
        lambda k, p: rcm_kernel.densify(k, True, np.array([p.start, p.goal]), 1e-300),
        lambda k, p: rcm_kernel.max_rcm_error(
            k, np.array([p.start]), np.zeros(3), np.ones(7), 0.0
        ),
        lambda k, p: rcm_kernel.insertion_line(
            k,
            k,
            p.start,
            np.zeros(3),
            np.array([0.0, 0.0, 1.0]),
            math.nan,
            0.1,
            1e-3,
            0.0,
            1e-9,
            20,
        ),
        lambda k, p: rcm_kernel.search(
            k,
            "rrt",
            p.start,
            p.goal,
            0.005,
            300,
            math.inf,
            0.01,
            False,
            rcm_kernel.Random(1),
            True,
        ),
        lambda k, p: rcm_kernel.time_parameterize(
            k, np.array([p.start, p.goal]), np.full(7, np.nan), ACCELERATION, PERIOD
        ),
    ],
)
def test_the_compiled_side_bounds_its_work(call):
    """Values that would make a loop endless or its count overflow are refused by the kernel."""
    problem = load_problem("seed_strict")
    kernel = native.NativeChecker.from_checker(
        ValidityChecker(ROBOT, problem.constraint, problem.checks)
    )
    with pytest.raises(ValueError):
        call(kernel.native, problem)
