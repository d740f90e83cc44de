"""iiwa_sim.trajectory without ROS: goal validation (joint names, times, values, limits) and the
reference the simulator's servos track."""

import math

import numpy as np
import pytest
from sim_helpers import LIMIT, NAMES, Q_SEED

from iiwa_sim.trajectory import (
    GoalError,
    Reference,
    check_positions,
    check_trajectory,
    joint_order,
)


def check(names=NAMES, times=(0.5, 1.0), positions=None, velocities=None, accelerations=None):
    positions = [Q_SEED, Q_SEED + 0.1] if positions is None else positions
    return check_trajectory(
        names,
        list(times),
        positions,
        velocities or [[]] * len(positions),
        accelerations or [[]] * len(positions),
        -LIMIT,
        LIMIT,
    )


def test_joints_may_come_in_any_order():
    reversed_names = NAMES[::-1]
    trajectory = check(
        reversed_names,
        positions=[Q_SEED[::-1], Q_SEED[::-1] + 0.1],
        velocities=[np.arange(7.0)[::-1]] * 2,
    )
    np.testing.assert_allclose(trajectory.positions, [Q_SEED, Q_SEED + 0.1])
    np.testing.assert_allclose(trajectory.velocities, [np.arange(7.0)] * 2)
    assert joint_order(reversed_names).tolist() == [6, 5, 4, 3, 2, 1, 0]


@pytest.mark.parametrize(
    "arguments, reason",
    [
        ({"names": NAMES[:6] + ["joint_7"]}, "missing ['iiwa_joint_7'], unknown ['joint_7']"),
        ({"names": NAMES[:6]}, "missing ['iiwa_joint_7']"),
        ({"names": NAMES[:6] + ["iiwa_joint_1"]}, "duplicate joint names ['iiwa_joint_1']"),
        ({"times": (), "positions": []}, "no points"),
        ({"times": (0.5, 0.5)}, "point 1: time_from_start 0.5 s is not after point 0's 0.5 s"),
        ({"times": (0.5, 0.2)}, "not after"),
        ({"times": (-0.1, 1.0)}, "point 0: time_from_start -0.1 s is negative"),
        ({"times": (0.5, math.nan)}, "point 1: time_from_start not finite"),
        ({"positions": [Q_SEED, np.r_[Q_SEED[:6], math.nan]]}, "point 1: positions: not finite"),
        ({"positions": [Q_SEED, np.r_[Q_SEED[:6], math.inf]]}, "not finite"),
        ({"positions": [Q_SEED, Q_SEED[:6]]}, "point 1: positions: 6 values, expected 7"),
        ({"positions": [Q_SEED, []]}, "point 1: positions: 0 values, expected 7"),
        (
            {"positions": [Q_SEED, np.r_[Q_SEED[:3], 2.2, Q_SEED[4:]]]},
            "point 1: positions: iiwa_joint_4 = 2.2 rad is beyond its limits [-2.0944, 2.0944]",
        ),
        ({"velocities": [np.zeros(7), []]}, "point 1: velocities: 0 values, expected 7 (or none"),
        ({"velocities": [np.zeros(7), np.zeros(8)]}, "point 1: velocities: 8 values"),
        ({"velocities": [np.zeros(7), np.full(7, math.nan)]}, "point 1: velocities: not finite"),
        (
            {"accelerations": [np.zeros(7), np.full(7, math.inf)]},
            "point 1: accelerations: not finite",
        ),
    ],
)
def test_invalid_trajectories_are_rejected_with_the_reason(arguments, reason):
    with pytest.raises(GoalError) as error:
        check(**arguments)
    assert reason in str(error.value)


def test_position_checks():
    np.testing.assert_array_equal(check_positions(LIMIT, -LIMIT, LIMIT), LIMIT)  # the limit is in
    for values, reason in (
        (Q_SEED[:6], "6 values, expected 7"),
        (np.r_[Q_SEED[:6], math.inf], "not finite"),
        (np.r_[Q_SEED[:6], 3.1], "iiwa_joint_7 = 3.1 rad is beyond its limits"),
    ):
        with pytest.raises(GoalError) as error:
            check_positions(values, -LIMIT, LIMIT, "position command")
        assert str(error.value).startswith("position command: ") and reason in str(error.value)


def assert_samples(reference, *expected):
    """Each (t, q, v) of `expected`: the reference samples position q and velocity v (all joints)
    at t."""
    for t, q, v in expected:
        q_ref, v_ref = reference.sample(t)
        np.testing.assert_allclose(q_ref, q, atol=1e-12, err_msg=f"t = {t}")
        np.testing.assert_allclose(v_ref, np.full(7, v), atol=1e-12, err_msg=f"t = {t}")


def test_reference_is_the_piecewise_linear_interpolation_with_velocities_fed_forward():
    velocities = [np.zeros(7), np.full(7, 0.2), np.zeros(7)]
    reference = Reference(
        check(
            times=(0.0, 1.0, 3.0),
            positions=[Q_SEED, Q_SEED + 0.1, Q_SEED + 0.5],
            velocities=velocities,
        ),
        start=Q_SEED,  # the arm: a first point at time 0 away from it is refused (supervision)
    )
    assert_samples(
        reference,
        (-1.0, Q_SEED, 0.0),  # before the start: holds the start position
        (0.0, Q_SEED, 0.0),
        (0.25, Q_SEED + 0.025, 0.05),
        (2.0, Q_SEED + 0.3, 0.1),
        (3.0, Q_SEED + 0.5, 0.0),
        (10.0, Q_SEED + 0.5, 0.0),
    )
    assert reference.duration == 3.0


def test_reference_enters_a_late_first_point_smoothly_from_the_start_and_holds_the_last():
    reference = Reference(check(times=(0.5, 1.5)), start=Q_SEED - 0.2)  # no velocities: slopes
    assert_samples(
        reference,
        (0.0, Q_SEED - 0.2, 0.0),  # from rest: no velocity step
        (0.25, Q_SEED - 0.1, 0.6),  # the cubic's middle: 1.5 x the mean speed
        (1.0, Q_SEED + 0.05, 0.1),
        (1.5, Q_SEED + 0.1, 0.0),
        (7.0, Q_SEED + 0.1, 0.0),
    )
    np.testing.assert_array_equal(Reference.hold(Q_SEED).sample(0.0)[0], Q_SEED)
