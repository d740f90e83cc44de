"""The patient body and the port checks: the default scene's port on the torso, a needle entering
beside the port fails port_crossing, port checks need the tilt check, `rcm check`'s needle modes,
and every patient shape's gauge and closed-form line entry against sampling."""

import math
import subprocess

import numpy as np
import pytest
from insertion_helpers import BODY, PLANNER, PORT, PROBLEM

from rcm_planner.core import RcmConstraint, body_entry_violation
from rcm_planner.core.ik import solve_tip_ik


def test_default_scene_puts_the_port_on_the_patient_body():
    assert (
        PLANNER.settings.problem == "seed_patient"
        and BODY is not None
        and BODY.kind == "ellipsoid"
    )
    assert abs(BODY.depth_value(PORT.point) - 1.0) < 1e-5  # the centre is given to the micrometre
    assert BODY.surface_normal(PORT.point) @ PORT.outward_normal > math.cos(math.radians(0.1))
    outside = PLANNER.checker(None, "outside")
    assert outside.check(PROBLEM.home).ok, outside.check(PROBLEM.home).message()
    report = outside.check(PROBLEM.start)  # the seed's start has the needle inside the torso
    assert not report.ok and "torso" in report.message()
    assert PLANNER.checker().check(PROBLEM.start).ok


def test_port_crossing_check_rejects_entering_beside_the_port():
    """A needle whose axis passes within the tolerance of the port but, tilted, enters the body
    further than the tolerance from it, fails port_crossing (not rcm)."""
    inward = -PORT.outward_normal
    side = np.cross(inward, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    tilt = math.radians(55.0)
    axis = math.cos(tilt) * inward + math.sin(tilt) * side
    shifted = RcmConstraint(
        point=PORT.point
        + 0.008 * np.cross(axis, np.cross(side, axis)) / np.linalg.norm(np.cross(side, axis)),
        tolerance=0.01,
    )
    # Axis through a point 8 mm from the port, tilted 55 deg: the tip IK on that point.
    checker = PLANNER.checker(None, "on_axis")
    aimed = type(checker)(checker.robot, shifted, checker.settings, ())
    ik = solve_tip_ik(
        aimed, shifted.point + 0.08 * axis, [PROBLEM.start], np.random.default_rng(3)
    )
    assert ik.q is not None, ik.reason
    report = PLANNER.checker().check(ik.q)
    assert report.get("rcm").ok and report.get("rcm").value == pytest.approx(0.008, abs=1e-3)
    assert not report.get("port_crossing").ok, report.get("port_crossing")
    assert "enters the body" in body_entry_violation(PLANNER.checker(None, "on_axis"), ik.q)


def test_port_checks_need_the_tilt_check():
    from dataclasses import replace

    from rcm_planner.core import ValidityChecker

    with pytest.raises(ValueError, match="checks.orientation must be on"):
        ValidityChecker(
            PLANNER.robot, PORT, replace(PLANNER.checks, orientation=False), PROBLEM.obstacles
        )


def rcm_check(*arguments):
    """`rcm check` on the default scene's problem with `arguments`."""
    from rcm_planner.bringup import executable

    return subprocess.run(
        [str(executable("rcm_planner", "rcm")), "check", "--problem", "seed_patient", *arguments],
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_rcm_check_reports_the_needle_modes():
    outside = rcm_check("--needle", "outside")
    assert (
        outside.returncode == 0
        and "(needle outside)" in outside.stdout
        and "torso" in outside.stdout
    ), outside
    inside = rcm_check("--needle", "outside", "--q", *map(str, PROBLEM.start))
    assert (
        inside.returncode == 1
        and "FAIL obstacles" in inside.stdout
        and "torso / needle_1" in inside.stdout
    )
    through = rcm_check()
    assert (
        through.returncode == 0
        and "port_crossing" in through.stdout
        and "tip_in_body" in through.stdout
    )


@pytest.mark.parametrize(
    "entry",
    [
        {
            "name": "b",
            "type": "box",
            "center": [0.8, 0.6, 0.3],
            "size": [0.4, 0.6, 0.3],
            "rpy": [0.2, -0.1, 0.5],
        },
        {
            "name": "e",
            "type": "ellipsoid",
            "center": [0.8, 0.6, 0.3],
            "radii": [0.2, 0.3, 0.15],
            "rpy": [0.0, 0.3, 0.2],
        },
        {"name": "s", "type": "sphere", "center": [0.8, 0.6, 0.3], "radius": 0.2},
    ],
)
def test_patient_body_gauge_and_line_entry_match_sampling(entry):
    """Every patient shape: the closed-form entry point of a segment is where sampling along it
    first finds the gauge below 1, and the gauge changes no faster than depth_rate."""
    from rcm_planner.core.obstacles import parse_obstacles

    (body,) = parse_obstacles([{**entry, "role": "patient"}])
    rng = np.random.default_rng(2)
    for _ in range(60):
        base, tip = (
            body.shape.center + rng.uniform(-0.6, 0.6, 3),
            body.shape.center + rng.uniform(-0.3, 0.3, 3),
        )
        along = np.linspace(0.0, 1.0, 2001)
        inside = [body.depth_value(base + s * (tip - base)) < 1.0 for s in along]
        found = body.entry(base, tip)
        if not any(inside):
            assert found is None
            continue
        first = base + along[inside.index(True)] * (tip - base)
        assert (
            found is not None
            and np.linalg.norm(found - first) <= np.linalg.norm(tip - base) / 2000 + 1e-9
        )
        x, y = base, base + rng.normal(0, 0.01, 3)
        assert (
            abs(body.depth_value(x) - body.depth_value(y))
            <= body.depth_rate * np.linalg.norm(x - y) + 1e-12
        )
