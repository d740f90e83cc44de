"""A FollowJointTrajectory goal's own tolerances (iiwa_sim.physics.goal_tolerances,
iiwa_sim.execution.joint_tolerances): as a joint_trajectory_controller takes them from the goal,
but only ever tightening the simulator's supervisor, never loosening it."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from test_supervision import LIMITS, PORT, Arm, smooth

from iiwa_sim.execution import joint_tolerances
from iiwa_sim.physics import Goal, GoalState, goal_tolerances
from iiwa_sim.trajectory import GoalError

NAMES = [f"lbr_A{i}" for i in range(1, 8)]


def test_a_goals_tolerances_tighten_and_never_loosen():
    q = np.zeros(7)
    path, late = goal_tolerances(Goal(1, q, None), LIMITS)
    assert path.tolist() == [0.05] * 7 and late == 1.0
    own = np.array([0.01, 0.1, 0.0, 0.05, 0.02, 0.0, 1.0])
    path, late = goal_tolerances(Goal(1, q, None, None, own, 0.5), LIMITS)
    assert path.tolist() == [0.01, 0.05, 0.05, 0.05, 0.02, 0.05, 0.05] and late == 0.5
    assert goal_tolerances(Goal(1, q, None, None, None, 3.0), LIMITS)[1] == 1.0
    off = replace(LIMITS, path_tolerance=0.0)  # the simulator's check off: the goal's applies
    assert goal_tolerances(Goal(1, q, None, None, own, 0.0), off)[0].tolist() == [
        0.01,
        0.1,
        0.0,
        0.05,
        0.02,
        0.0,
        1.0,
    ]


def test_joint_tolerances_by_name_and_their_errors():
    def tolerance(name, position):
        return SimpleNamespace(name=name, position=position)

    assert joint_tolerances([], NAMES) is None
    found = joint_tolerances([tolerance("lbr_A3", 0.02), tolerance("lbr_A1", -1.0)], NAMES)
    assert found.tolist() == [0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0]  # -1 (erase): the simulator's
    with pytest.raises(GoalError, match="path_tolerance: unknown joint 'iiwa_joint_1'"):
        joint_tolerances([tolerance("iiwa_joint_1", 0.1)], NAMES)
    with pytest.raises(GoalError, match="path_tolerance of lbr_A2: not finite"):
        joint_tolerances([tolerance("lbr_A2", float("nan"))], NAMES)


def test_a_goal_with_a_tight_path_tolerance_is_stopped_by_it():
    arm = Arm()  # the simulator's path tolerance 0.05 rad
    arm.physics.start()
    try:
        tight = np.full(7, 1e-5)  # tighter than the servo tracks
        motion = smooth(arm.q0, [0, 0, 0, -0.3, 0, 0, 0], 1.0)
        state, reason = arm.run(Goal(1, motion, None, PORT, tight, 0.0))
    finally:
        arm.physics.stop()
    assert state == GoalState.ABORTED, reason
    assert (
        reason.startswith("path tolerance: iiwa_joint_") and "(path_tolerance 1e-05 rad)" in reason
    )
