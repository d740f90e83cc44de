"""The core checks: RCM, orientation, tilt, safety radius, joint limits, collisions, edges."""

import dataclasses
import math

import numpy as np
import pytest

from rcm_planner.core import (
    CheckSettings,
    ConstraintError,
    Obstacle,
    ObstacleError,
    ProblemError,
    RcmConstraint,
    RobotModel,
    ValidityChecker,
    available_problems,
    load_problem,
    project_to_rcm,
    rcm_residual,
    tool_geometry,
)

FOLDED_ARM = np.array([0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.0])  # the needle folds back into link 1


@pytest.fixture(scope="module")
def robot():
    return RobotModel()


@pytest.fixture(scope="module")
def strict():
    return load_problem("seed_strict")


@pytest.fixture(scope="module")
def report_problem():
    return load_problem("seed_report")


@pytest.fixture(scope="module")
def checker(robot, strict):
    return ValidityChecker(robot, strict.constraint, strict.checks, strict.obstacles)


def test_both_seed_problems_load(strict, report_problem):
    assert {"seed_report", "seed_strict"} <= set(available_problems())
    assert strict.checks.edges == "dense" and report_problem.checks.edges == "nodes_only"
    assert (
        report_problem.constraint.tolerance == 0.02
        and not report_problem.constraint.has_orientation
    )
    np.testing.assert_allclose(np.linalg.norm(strict.constraint.outward_normal), 1.0)


def test_seed_start_and_goal_are_off_the_rcm_by_the_reported_amounts(robot, strict):
    data = robot.create_data()
    distances = [
        tool_geometry(*data.tool(q), strict.constraint.point).rcm_distance
        for q in (strict.start_raw, strict.goal_raw)
    ]
    assert distances[0] == pytest.approx(0.0108, abs=5e-5)
    assert distances[1] == pytest.approx(0.0079, abs=1e-4)


def test_projected_seed_configurations_lie_on_the_rcm(robot, strict, checker):
    data = robot.create_data()
    for raw, stored in ((strict.start_raw, strict.start), (strict.goal_raw, strict.goal)):
        assert tool_geometry(*data.tool(stored), strict.constraint.point).rcm_distance < 1e-9
        projected = project_to_rcm(data, raw, strict.constraint.point)
        assert projected.converged and projected.residual < 1e-9
        np.testing.assert_allclose(projected.q, stored, atol=1e-6)
        assert checker.check(stored).ok, checker.check(stored).message()


def test_raw_seed_start_fails_strict_rcm_but_passes_the_seeds_own_radius(
    robot, strict, report_problem, checker
):
    failure = checker.check(strict.start_raw).failures
    assert [f.name for f in failure] == ["rcm"]
    assert failure[0].value == pytest.approx(0.0108, abs=5e-5) and failure[0].limit == 0.01
    seed_checker = ValidityChecker(robot, report_problem.constraint, report_problem.checks)
    assert seed_checker.check(report_problem.start).ok


def test_residual_jacobian_matches_finite_differences(robot, strict):
    from rcm_planner.core import rcm_residual_jacobian

    data = robot.create_data()
    q = strict.start_raw
    _, jacobian = rcm_residual_jacobian(data, q, strict.constraint.point)
    eps = 1e-7
    numeric = np.column_stack(
        [
            (
                rcm_residual(data, q + eps * e, strict.constraint.point)
                - rcm_residual(data, q - eps * e, strict.constraint.point)
            )
            / (2 * eps)
            for e in np.eye(7)
        ]
    )
    np.testing.assert_allclose(jacobian, numeric, atol=1e-7)


def constraint_with(strict, **changes) -> RcmConstraint:
    return dataclasses.replace(strict.constraint, **changes)


def names_failing(robot, constraint, q, settings=None):
    checker = ValidityChecker(robot, constraint, settings or CheckSettings())
    return [f.name for f in checker.check(q).failures]


def test_rcm_between_rejects_a_port_behind_the_tool_base(robot, strict):
    data = robot.create_data()
    base, tip = data.tool(strict.start)
    behind = base - 0.05 * (tip - base) / np.linalg.norm(tip - base)
    constraint = RcmConstraint(point=behind, tolerance=0.06)
    # The port is 5 cm behind the base: within tolerance of the segment's end, but not between.
    assert names_failing(robot, constraint, strict.start) == ["rcm_between"]


def test_orientation_rejects_a_tool_pointing_out_of_the_body(robot, strict):
    flipped = constraint_with(
        strict, outward_normal=-strict.constraint.outward_normal, max_tilt=0.0, safety_radius=0.0
    )
    assert names_failing(robot, flipped, strict.start) == ["orientation"]
    no_orientation = constraint_with(
        strict, outward_normal=[0, 0, 0], max_tilt=0.0, safety_radius=0.0
    )
    assert names_failing(robot, no_orientation, strict.start) == []


def test_joint_limits_reject_and_can_be_turned_off(robot, strict):
    q = strict.start.copy()
    q[1] = math.radians(121)
    failures = ValidityChecker(robot, strict.constraint, strict.checks).check(q).failures
    assert "joint_limits" in [f.name for f in failures]
    assert next(f for f in failures if f.name == "joint_limits").detail == "iiwa_joint_2"
    off = CheckSettings(joint_limits=False)
    assert "joint_limits" not in names_failing(robot, strict.constraint, q, off)


def test_self_collision_catches_a_folded_arm(robot, strict):
    loose = RcmConstraint(point=strict.constraint.point, tolerance=0.1)
    checker = ValidityChecker(robot, loose, CheckSettings())
    value = checker.check(FOLDED_ARM).get("self_collision")
    assert not value.ok and "needle" in value.detail and "iiwa_link_1" in value.detail
    unchecked = ValidityChecker(robot, loose, CheckSettings(self_collision=False))
    assert "self_collision" not in [v.name for v in unchecked.check(FOLDED_ARM).values]


def test_home_pose_is_free_of_self_collision(robot, strict):
    checker = ValidityChecker(
        robot, RcmConstraint(point=[0, 0, 2], tolerance=0.1), CheckSettings()
    )
    value = checker.check(np.zeros(7)).get("self_collision")
    assert value.ok and value.value > 0.01


@pytest.mark.parametrize(
    "spec",
    [
        {"type": "sphere", "center": None, "radius": 0.05},
        {"type": "box", "center": None, "size": [0.1, 0.1, 0.1]},
        {"type": "capsule", "a": None, "b": None, "radius": 0.03},
    ],
)
def test_obstacles_on_the_arm_are_caught_and_far_ones_are_not(robot, strict, spec):
    data = robot.create_data()
    data.update(strict.start)
    elbow = data.data.oMi[4].translation
    for where, blocked in ((elbow, True), (elbow + [0, 0, 3.0], False)):
        values = dict(spec)
        for key in ("center", "a"):
            if key in values:
                values[key] = where
        if "b" in values:
            values["b"] = where + [0.0, 0.1, 0.0]
        obstacle = Obstacle.from_dict(values)
        checker = ValidityChecker(robot, strict.constraint, strict.checks, (obstacle,))
        value = checker.check(strict.start).get("obstacles")
        assert value.ok != blocked, str(value)
        if blocked:
            assert value.detail.startswith("obstacle_0 / iiwa_link_")


def test_edge_check_rejects_the_straight_line_from_start_to_goal(robot, strict, checker):
    data = robot.create_data()
    errors = [
        tool_geometry(
            *data.tool(strict.start + s * (strict.goal - strict.start)), strict.constraint.point
        ).rcm_distance
        for s in np.linspace(0, 1, 201)
    ]
    assert max(errors) > strict.constraint.tolerance  # the straight line really leaves the port
    edge = checker.check_edge(strict.start, strict.goal)
    assert not edge.ok and 0.0 < edge.fraction < 1.0


def test_edge_check_finds_a_violation_between_valid_samples(robot, strict):
    """Both ends valid, the middle not: a nodes-only check misses it, the dense check does not."""
    data = robot.create_data()
    rcm = constraint_with(strict, tolerance=0.011, safety_radius=0.0, max_tilt=0.0)
    dense = ValidityChecker(robot, rcm, CheckSettings(safety_radius=False))
    nodes_only = ValidityChecker(
        robot, rcm, CheckSettings(safety_radius=False, edges="nodes_only")
    )
    q_end = strict.goal.copy()
    assert dense.check(strict.start).ok and dense.check(q_end).ok
    worst = max(
        tool_geometry(
            *data.tool(strict.start + s * (q_end - strict.start)), rcm.point
        ).rcm_distance
        for s in np.linspace(0, 1, 201)
    )
    assert worst > rcm.tolerance
    assert nodes_only.check_edge(strict.start, q_end).ok
    assert not dense.check_edge(strict.start, q_end).ok


def test_edge_check_rejects_invalid_ends(robot, strict, checker):
    assert not checker.check_edge(strict.start, strict.start_raw).ok
    q = strict.start.copy()
    q[0] = 3.5
    edge = checker.check_edge(strict.start, q)
    assert not edge.ok and edge.failure.get("joint_limits").detail == "iiwa_joint_1"


@pytest.mark.parametrize(
    "bad, field",
    [
        ({"tolerance": 0.0}, "rcm.tolerance"),
        ({"tolerance": -0.01}, "rcm.tolerance"),
        ({"tolerance": float("nan")}, "rcm.tolerance"),
        ({"outward_normal": [0, 0, 2]}, "rcm.outward_normal"),
        ({"point": [0, 0]}, "rcm.point"),
        ({"point": [0, float("inf"), 0]}, "rcm.point"),
        ({"safety_radius": -1}, "rcm.safety_radius"),
        ({"max_tilt": 4.0}, "rcm.max_tilt"),
    ],
)
def test_bad_constraints_name_the_field(strict, bad, field):
    with pytest.raises(ConstraintError, match=field.replace(".", r"\.")):
        constraint_with(strict, **bad)


def test_bad_inputs_are_clear_errors(robot, checker):
    with pytest.raises(ValueError, match="7 joint angles"):
        checker.check(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        checker.check(np.full(7, np.nan))
    with pytest.raises(ObstacleError, match="radius"):
        Obstacle.from_dict({"type": "sphere", "center": [0, 0, 0], "radius": 0})
    with pytest.raises(ObstacleError, match="type"):
        Obstacle.from_dict({"type": "cone"})
    with pytest.raises(ProblemError, match="not found"):
        load_problem("no_such_problem")
    with pytest.raises(ValueError, match="checks.edges"):
        CheckSettings(edges="sometimes")
