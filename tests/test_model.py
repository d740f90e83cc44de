"""One robot description: Pinocchio (URDF), MuJoCo (MJCF generated from it) and the KUKA DH table
agree."""

import math

import mujoco
import numpy as np
import pytest

from iiwa_needle_description import mjcf
from rcm_planner.core import JOINT_NAMES, RobotModel

# LBR iiwa 7 R800, standard DH (a = 0), from KUKA's data as used by the seed code: the independent
# oracle.
DH_ALPHA_DEG = (-90, 90, 90, -90, -90, 90, 0)
DH_D = (0.34, 0.0, 0.40, 0.0, 0.40, 0.0, 0.126)
NEEDLE_LENGTH = 0.519
LIMITS_DEG = (170, 120, 170, 120, 170, 120, 175)
VELOCITY_DEG_S = (98, 98, 100, 130, 140, 180, 180)
TORQUE_NM = (176, 176, 110, 110, 110, 40, 40)


def dh_flange(q):
    transform = np.eye(4)
    for theta, alpha, d in zip(q, np.radians(DH_ALPHA_DEG), DH_D):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        transform = transform @ np.array(
            [
                [ct, -st * ca, st * sa, 0.0],
                [st, ct * ca, -ct * sa, 0.0],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return transform


@pytest.fixture(scope="module")
def robot():
    return RobotModel()


def random_configurations(robot, count=1000, seed=7):
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper, size=(count, robot.nq))


def test_joint_names_limits_and_tool_match_the_datasheet(robot):
    assert robot.joint_names == JOINT_NAMES == tuple(f"iiwa_joint_{i}" for i in range(1, 8))
    np.testing.assert_allclose(robot.upper, np.radians(LIMITS_DEG), atol=1e-9)
    np.testing.assert_allclose(robot.lower, -np.radians(LIMITS_DEG), atol=1e-9)
    np.testing.assert_allclose(robot.velocity_limit, np.radians(VELOCITY_DEG_S), atol=1e-9)
    np.testing.assert_allclose(robot.effort_limit, TORQUE_NM)
    assert robot.tool_length == pytest.approx(NEEDLE_LENGTH)


def test_pinocchio_equals_dh_on_1000_configurations(robot):
    data = robot.create_data()
    worst = 0.0
    for q in random_configurations(robot):
        base, tip = data.tool(q)
        flange = dh_flange(q)
        expected_tip = flange[:3, 3] + NEEDLE_LENGTH * flange[:3, 2]
        worst = max(
            worst,
            np.abs(base - flange[:3, 3]).max(),
            np.abs(tip - expected_tip).max(),
            np.abs(data.flange_pose().rotation - flange[:3, :3]).max(),
        )
    assert worst < 1e-6


def test_mujoco_equals_pinocchio_on_1000_configurations(robot):
    model = mjcf.build_model()
    mj_data = mujoco.MjData(model)
    data = robot.create_data()
    worst = 0.0
    for q in random_configurations(robot, seed=11):
        mj_base, mj_tip = mjcf.site_positions(model, mj_data, q)
        base, tip = data.tool(q)
        worst = max(worst, np.abs(mj_base - base).max(), np.abs(mj_tip - tip).max())
    assert worst < 1e-6


def test_mujoco_model_keeps_limits_and_capsules(robot):
    model = mjcf.build_model()
    addresses = [model.joint(name).id for name in JOINT_NAMES]
    np.testing.assert_allclose(model.jnt_range[addresses, 1], robot.upper, atol=1e-9)
    assert model.nu == 7 and model.opt.timestep == pytest.approx(0.001)
    assert set(model.geom_type.tolist()) == {int(mujoco.mjtGeom.mjGEOM_CAPSULE)}
    assert model.ngeom == len(robot.capsules)


def test_motion_bounds_hold_for_random_small_motions(robot):
    """The per-joint bounds behind the edge-check resolution really bound how far the tool
    moves."""
    data = robot.create_data()
    weights = robot.tool_motion_weights("segment")
    turn = robot.tool_rotation_weights()
    rng = np.random.default_rng(3)
    for q in random_configurations(robot, count=300, seed=5):
        dq = rng.normal(size=7) * 0.02
        base0, tip0 = data.tool(q)
        base1, tip1 = data.tool(q + dq)
        moved = max(np.linalg.norm(base1 - base0), np.linalg.norm(tip1 - tip0))
        assert moved <= weights @ np.abs(dq) + 1e-12
        axis0, axis1 = (tip0 - base0) / NEEDLE_LENGTH, (tip1 - base1) / NEEDLE_LENGTH
        assert math.acos(min(1.0, axis0 @ axis1)) <= turn @ np.abs(dq) + 1e-9
    # Joint 7 spins the needle about its own axis: it cannot move the tool segment.
    assert weights[6] == 0.0 and turn[6] == 0.0


def test_tool_points_of_a_path_match_the_reference(robot):
    """Model.tools (the plan markers' tip path) against the Python model's kinematics."""
    from rcm_planner.core.native import native_model

    path = np.random.default_rng(5).uniform(robot.lower, robot.upper, size=(50, 7))
    bases, tips = native_model(robot).tools(path)
    data = robot.create_data()
    expected = np.array([np.concatenate(data.tool(q)) for q in path])
    np.testing.assert_allclose(np.hstack([bases, tips]), expected, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="path"):
        native_model(robot).tools(np.zeros((3, 6)))
