"""Checks against quantities computed independently of the checker: the RCM error, tilt and
safety distances from MuJoCo's own kinematics of the same URDF (not Pinocchio), and the certified
edge check against the densely sampled worst error of random edges on the manifold, with the
tolerance set just above and just below it (the Python reference and the compiled kernel)."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from iiwa_needle_description import mjcf
from rcm_planner.core import (
    CheckSettings,
    RcmConstraint,
    RobotModel,
    ValidityChecker,
    load_problem,
    native,
    project_to_rcm,
)

ROBOT = RobotModel()
STRICT = load_problem("seed_strict")
POINT = STRICT.constraint.point
MODEL = mjcf.build_model()
MJ_DATA = mujoco.MjData(MODEL)
RCM_ONLY = CheckSettings(
    orientation=False, safety_radius=False, self_collision=False, obstacles=False
)
EDGES = 40
DENSE = 4001  # samples of each edge's worst error


def tool_sites(q) -> tuple[np.ndarray, np.ndarray]:
    """Tool base and needle tip by MuJoCo's forward kinematics."""
    return mjcf.site_positions(MODEL, MJ_DATA, q)


def rcm_error(q) -> float:
    base, tip = tool_sites(q)
    along = tip - base
    s = np.clip((POINT - base) @ along / (along @ along), 0.0, 1.0)
    return float(np.linalg.norm(POINT - (base + s * along)))


def constraint_with(**changes) -> RcmConstraint:
    return dataclasses.replace(STRICT.constraint, **changes)


def failing(constraint, q) -> list[str]:
    return [f.name for f in ValidityChecker(ROBOT, constraint, CheckSettings()).check(q).failures]


def test_max_tilt_accepts_and_rejects_around_the_tilt_mujoco_measures():
    base, tip = tool_sites(STRICT.start)
    axis = (tip - base) / np.linalg.norm(tip - base)
    tilt = math.acos(float(-axis @ STRICT.constraint.outward_normal))
    assert failing(constraint_with(max_tilt=tilt + 1e-4), STRICT.start) == []
    assert failing(constraint_with(max_tilt=tilt - 1e-4), STRICT.start) == ["max_tilt"]


def test_safety_sphere_accepts_and_rejects_around_the_distances_mujoco_measures():
    base, tip = tool_sites(STRICT.start)
    tip_distance, base_distance = np.linalg.norm(tip - POINT), np.linalg.norm(base - POINT)
    assert tip_distance < base_distance
    assert failing(constraint_with(safety_radius=tip_distance - 1e-5), STRICT.start) == [
        "safety_tip"
    ]
    assert failing(constraint_with(safety_radius=tip_distance + 1e-5), STRICT.start) == []
    assert failing(constraint_with(safety_radius=base_distance - 1e-5), STRICT.start) == []
    assert failing(constraint_with(safety_radius=base_distance + 1e-5), STRICT.start) == [
        "safety_base"
    ]


def random_manifold_edges(count: int, seed: int = 3):
    """(q0, q1, worst RCM error by dense sampling) of edges between two configurations on the RCM
    manifold 0.1-0.5 rad apart; the straight edge leaves the manifold by 0.5-10 mm in between."""
    data, rng, edges = ROBOT.create_data(), np.random.default_rng(seed), []
    while len(edges) < count:
        first = project_to_rcm(data, STRICT.start + rng.normal(0, 0.3, 7), POINT)
        length, direction = rng.uniform(0.1, 0.5), rng.normal(size=7)
        second = project_to_rcm(
            data, first.q + length * direction / np.linalg.norm(direction), POINT
        )
        q0, q1 = first.q, second.q
        # Both ends on the manifold with the port between tool base and tip (the needle's line
        # through the port is not enough: the port may lie beyond the tip).
        if not (first.converged and second.converged) or max(rcm_error(q0), rcm_error(q1)) > 1e-6:
            continue
        worst = max(rcm_error(q0 + s * (q1 - q0)) for s in np.linspace(0.0, 1.0, DENSE))
        if 5e-4 < worst < 0.010:
            edges.append((q0, q1, worst))
    return edges


@pytest.fixture(scope="module")
def edges():
    return random_manifold_edges(EDGES)


@pytest.mark.parametrize("kernel", ["python", "native"])
def test_certified_edges_accept_just_above_and_reject_just_below_the_worst_error(edges, kernel):
    """Below the worst error the edge leaves the tolerance somewhere: it must be rejected (found
    or not certifiable). Above it by twice the certification's resolution (the edge fraction of
    its smallest step, min_edge_step, times how fast the error can change along the edge) it must
    be certified: the check may be conservative, but only by that much."""
    weights = ROBOT.tool_motion_weights("segment")
    for q0, q1, worst in edges:
        below = ValidityChecker(
            ROBOT, RcmConstraint(point=POINT, tolerance=worst - 1e-6), RCM_ONLY
        )
        resolution = below.min_edge_step * float(weights @ np.abs(q1 - q0))
        above = ValidityChecker(
            ROBOT, RcmConstraint(point=POINT, tolerance=worst + 2 * resolution), RCM_ONLY
        )
        if kernel == "native":
            below, above = (
                native.NativeChecker.from_checker(below),
                native.NativeChecker.from_checker(above),
            )
        rejected = below.check_edge(q0, q1)
        assert not rejected.ok, (worst, rejected.samples)
        accepted = above.check_edge(q0, q1)
        assert accepted.ok, (worst, resolution, accepted.reason)
