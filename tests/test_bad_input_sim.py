"""Malformed goals over DDS to one sim_node, in a DDS domain of its own: each is rejected with
the reason and does not move the robot, and a valid trajectory still succeeds afterwards."""

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest
from bad_requests import CASES, INF, NAN, STRICT, replaced
from builtin_interfaces.msg import Duration
from conftest import Processes, own_ros_node
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from sim_helpers import status_dict
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from rcm_msgs.msg import TrajectoryStatus
from rcm_planner.bringup import executable
from rcm_planner.core import JOINT_NAMES

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

INITIAL = STRICT.start.tolist()


def _point(t, positions, velocities=(), accelerations=()):
    seconds = math.floor(t) if math.isfinite(t) else 0
    duration = Duration(
        sec=int(seconds), nanosec=int(round((t - seconds) * 1e9)) if math.isfinite(t) else 0
    )
    return JointTrajectoryPoint(
        positions=list(positions),
        velocities=list(velocities),
        accelerations=list(accelerations),
        time_from_start=duration,
    )


def _trajectory(names=JOINT_NAMES, points=None):
    if points is None:
        points = [_point(0.5, INITIAL)]
    return JointTrajectory(joint_names=list(names), points=points)


# id: (message to /iiwa/joint_trajectory or /iiwa/joint_position_command, reason substrings)
TRAJECTORY_CASES = {
    "no_points": (_trajectory(points=[]), ["no points"]),
    "missing_joint": (
        _trajectory(names=JOINT_NAMES[:6], points=[_point(0.5, INITIAL[:6])]),
        ["joint names", "missing ['iiwa_joint_7']"],
    ),
    "unknown_joint": (_trajectory(names=list(JOINT_NAMES[:6]) + ["elbow"]), ["unknown ['elbow']"]),
    "duplicate_joint": (
        _trajectory(names=list(JOINT_NAMES[:6]) + [JOINT_NAMES[0]]),
        ["duplicate joint names"],
    ),
    "positions_short": (
        _trajectory(points=[_point(0.5, INITIAL[:5])]),
        ["point 0: positions: 5 values"],
    ),
    "positions_nan": (
        _trajectory(points=[_point(0.5, replaced(INITIAL, 1, NAN))]),
        ["point 0: positions", "not finite"],
    ),
    "positions_beyond_limit": (
        _trajectory(points=[_point(0.2, INITIAL), _point(0.5, replaced(INITIAL, 3, -2.5))]),
        ["point 1: positions", "iiwa_joint_4", "beyond its limits"],
    ),
    "times_not_increasing": (
        _trajectory(points=[_point(0.5, INITIAL), _point(0.5, INITIAL)]),
        ["point 1", "times must increase strictly"],
    ),
    "time_negative": (
        JointTrajectory(
            joint_names=list(JOINT_NAMES),
            points=[
                JointTrajectoryPoint(
                    positions=INITIAL, time_from_start=Duration(sec=-1, nanosec=0)
                )
            ],
        ),
        ["point 0", "negative"],
    ),
    "velocities_wrong_length": (
        _trajectory(points=[_point(0.5, INITIAL, velocities=[0.0] * 3)]),
        ["point 0: velocities: 3 values"],
    ),
    "accelerations_nan": (
        _trajectory(points=[_point(0.5, INITIAL, accelerations=[NAN] * 7)]),
        ["point 0: accelerations", "not finite"],
    ),
    "position_command_short": (
        Float64MultiArray(data=INITIAL[:4]),
        ["position command: 4 values, expected 7"],
    ),
    "position_command_inf": (
        Float64MultiArray(data=replaced(INITIAL, 0, INF)),
        ["position command", "not finite"],
    ),
    "position_command_beyond_limit": (
        Float64MultiArray(data=replaced(INITIAL, 1, 2.5)),
        ["position command", "iiwa_joint_2", "beyond its limits"],
    ),
}


def test_the_cases_are_at_least_thirty():
    assert len(CASES) + len(TRAJECTORY_CASES) >= 30


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """sim_node in a DDS domain of its own (the planner's domain has to stay without
    /joint_states)."""
    domain = (int(os.environ["ROS_DOMAIN_ID"]) + 37) % 200 + 1
    processes = Processes(tmp_path_factory.mktemp("bad_input_sim"))
    try:
        with own_ros_node("bad_input", domain) as node:
            executor = SingleThreadedExecutor(context=node.context)
            executor.add_node(node)
            try:
                process = processes.start(
                    "sim_node",
                    [str(executable("iiwa_sim", "sim_node"))],
                    env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                )
                world = _talk_to(process, processes, node, executor)
                yield world
                assert process.poll() is None, "sim_node died:\n" + processes.log(process)
            finally:
                executor.shutdown()
    finally:
        processes.stop_all()


def _talk_to(process, processes, node, executor):
    """The simulator's statuses and joint states as they come, and publishers of goals to it; once
    it publishes both and listens."""
    statuses, states = [], []
    node.create_subscription(
        TrajectoryStatus,
        "/iiwa/trajectory_status",
        lambda m: statuses.append(status_dict(m)),
        LATCHED,
    )
    node.create_subscription(JointState, "/joint_states", states.append, 10)
    publishers = {
        JointTrajectory: node.create_publisher(JointTrajectory, "/iiwa/joint_trajectory", 10),
        Float64MultiArray: node.create_publisher(
            Float64MultiArray, "/iiwa/joint_position_command", 10
        ),
    }

    def wait(condition, timeout, what):
        spin_until(executor, condition, timeout, what, lambda: processes.assert_alive(process))

    world = SimpleNamespace(
        process=process,
        processes=processes,
        executor=executor,
        statuses=statuses,
        states=states,
        publishers=publishers,
        wait=wait,
    )
    world.wait(
        lambda: (
            states and statuses and all(p.get_subscription_count() for p in publishers.values())
        ),
        60,
        "the simulator's /joint_states, status and subscriptions",
    )
    return world


def _send_and_wait(sim, message, timeout=20):
    last_id = max(s["id"] for s in sim.statuses)
    sim.publishers[type(message)].publish(message)
    sim.wait(
        lambda: any(
            s["id"] > last_id and s["state"] in ("rejected", "succeeded") for s in sim.statuses
        ),
        timeout,
        "the simulator's status for the goal",
    )
    return next(
        s for s in sim.statuses if s["id"] > last_id and s["state"] in ("rejected", "succeeded")
    )


def _position(state):
    return np.array([state.position[list(state.name).index(n)] for n in JOINT_NAMES])


@pytest.mark.parametrize("case", list(TRAJECTORY_CASES))
def test_malformed_goal_is_rejected_by_the_simulator_with_the_reason(sim, case):
    message, needles = TRAJECTORY_CASES[case]
    before = _position(sim.states[-1])
    status = _send_and_wait(sim, message)
    assert status["state"] == "rejected", status
    for needle in needles:
        assert needle in status["reason"], f"{case}: {needle!r} not in {status['reason']!r}"
    count = len(sim.states)
    sim.wait(lambda: len(sim.states) > count + 5, 20, "more joint states")
    assert np.abs(_position(sim.states[-1]) - before).max() < 1e-3, (
        "a rejected goal moved the robot"
    )


def test_a_valid_trajectory_still_succeeds_after_the_malformed_ones(sim):
    target = (np.array(INITIAL) + 0.05).tolist()
    status = _send_and_wait(
        sim, _trajectory(points=[_point(0.0, INITIAL), _point(0.5, target)]), timeout=30
    )
    assert status["state"] == "succeeded", status
    # (the joint states queued before the status may still be on their way: wait for one at the
    # target)
    sim.wait(
        lambda: np.abs(_position(sim.states[-1]) - target).max() < 1e-3,
        10,
        "joint states at the target",
    )
