"""iiwa_sim's simulator: goal validation and reference (no ROS), servo tuning, and sim_node as a
real process over DDS (started as `ros2 run iiwa_sim sim_node` would)."""

import math
import signal
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from iiwa_needle_description import JOINT_NAMES, START_POSE, mjcf, named_pose, urdf_path
from iiwa_sim.sim_node import PARAMETERS
from iiwa_sim.trajectory import (
    GoalError,
    Reference,
    check_positions,
    check_trajectory,
    joint_order,
)
from rcm_msgs.msg import TrajectoryStatus
from rcm_planner.core import load_problem

ROOT = Path(__file__).resolve().parents[1]
SIM_NODE = ROOT / "ros2_ws/install/iiwa_sim/lib/iiwa_sim/sim_node"
LIMIT = np.radians([170, 120, 170, 120, 170, 120, 175])
Q_SEED = np.array(
    [
        0.455635372213,
        0.477677823071,
        0.385052713752,
        -0.898410313466,
        -0.399524854051,
        1.087419150574,
        -0.715610459984,
    ]
)
NAMES = list(JOINT_NAMES)


# --- goal validation and the reference (plain functions, no ROS)
# ------------------------------------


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


def test_reference_is_the_piecewise_linear_interpolation_with_velocities_fed_forward():
    velocities = [np.zeros(7), np.full(7, 0.2), np.zeros(7)]
    reference = Reference(
        check(
            times=(0.0, 1.0, 3.0),
            positions=[Q_SEED, Q_SEED + 0.1, Q_SEED + 0.5],
            velocities=velocities,
        ),
        start=Q_SEED - 1.0,
    )
    for t, q, v in (
        (-1.0, Q_SEED - 1.0, 0.0),  # before the start: holds the start position
        (0.0, Q_SEED, 0.0),
        (0.25, Q_SEED + 0.025, 0.05),
        (2.0, Q_SEED + 0.3, 0.1),
        (3.0, Q_SEED + 0.5, 0.0),
        (10.0, Q_SEED + 0.5, 0.0),
    ):
        q_ref, v_ref = reference.sample(t)
        np.testing.assert_allclose(q_ref, q, atol=1e-12, err_msg=f"t = {t}")
        np.testing.assert_allclose(v_ref, np.full(7, v), atol=1e-12, err_msg=f"t = {t}")
    assert reference.duration == 3.0


def test_reference_enters_a_late_first_point_from_the_start_and_holds_the_last():
    reference = Reference(check(times=(0.5, 1.5)), start=Q_SEED - 0.2)  # no velocities: slopes
    for t, q, v in (
        (0.0, Q_SEED - 0.2, 0.4),
        (0.25, Q_SEED - 0.1, 0.4),
        (1.0, Q_SEED + 0.05, 0.1),
        (1.5, Q_SEED + 0.1, 0.0),
        (7.0, Q_SEED + 0.1, 0.0),
    ):
        q_ref, v_ref = reference.sample(t)
        np.testing.assert_allclose(q_ref, q, atol=1e-12, err_msg=f"t = {t}")
        np.testing.assert_allclose(v_ref, np.full(7, v), atol=1e-12, err_msg=f"t = {t}")
    np.testing.assert_array_equal(Reference.hold(Q_SEED).sample(0.0)[0], Q_SEED)


def test_the_robot_starts_at_the_seeds_start_from_the_description():
    assert PARAMETERS["initial_pose"][0] == START_POSE
    np.testing.assert_array_equal(named_pose(START_POSE), load_problem("seed_strict").start)


def test_servos_are_at_least_critically_damped_in_every_posture():
    model = mjcf.build_model()
    data = mujoco.MjData(model)
    kp, kv = model.actuator_gainprm[:, 0], -model.actuator_biasprm[:, 2]
    inertia = np.zeros((model.nv, model.nv))
    for q in np.random.default_rng(5).uniform(-LIMIT, LIMIT, size=(500, 7)):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, inertia)
        assert np.all(kv >= 2.0 * np.sqrt(kp * np.diag(inertia))), q


# --- the node over DDS
# ---------------------------------------------------------------------------------


def set_time(field, seconds):
    """Fill a builtin_interfaces Time or Duration."""
    field.sec, field.nanosec = divmod(round(seconds * 1e9), 1_000_000_000)


def ros_value(value):
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(value)


STATE_NAMES = {
    getattr(TrajectoryStatus, name): name.lower()
    for name in ("IDLE", "EXECUTING", "SUCCEEDED", "PREEMPTED", "REJECTED", "CANCELED")
}


def status_dict(msg: TrajectoryStatus) -> dict:
    return {
        "state": STATE_NAMES[msg.state],
        "reason": msg.reason,
        "id": msg.goal_id,
        "stamp": msg.stamp.sec + 1e-9 * msg.stamp.nanosec,
    }


class Sim:
    """sim_node as a process, and this test's node talking to it."""

    def __init__(self, processes, node, *arguments, **parameters):
        command = [str(SIM_NODE), "--ros-args", *arguments]
        for name, value in parameters.items():
            command += ["-p", f"{name}:={ros_value(value)}"]
        self.processes, self.node = processes, node
        self.process = processes.start("sim_node", command)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.latched = QoSProfile(
            depth=10,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.states, self.statuses, self.clocks = [], [], []
        # Statuses first: the executor serves ready subscriptions in the order they were made, and
        # at real_time_factor 0 the joint states and clock would always be ready before them.
        node.create_subscription(
            TrajectoryStatus,
            "/iiwa/trajectory_status",
            lambda msg: self.statuses.append(status_dict(msg)),
            self.latched,
        )
        node.create_subscription(JointState, "/joint_states", self.states.append, 1000)
        node.create_subscription(Clock, "/clock", self.clocks.append, 1000)
        self.trajectory_pub = node.create_publisher(JointTrajectory, "/iiwa/joint_trajectory", 10)
        self.command_pub = node.create_publisher(
            Float64MultiArray, "/iiwa/joint_position_command", 10
        )
        self.wait_for(
            lambda: (
                self.states
                and self.trajectory_pub.get_subscription_count()
                and self.command_pub.get_subscription_count()
            ),
            30.0,
            "the first joint state",
        )

    def wait_for(self, condition, timeout, what):
        deadline = time.monotonic() + timeout
        while not condition():
            assert self.process.poll() is None, (
                f"sim_node exited:\n{self.processes.log(self.process)}"
            )
            assert time.monotonic() < deadline, (
                f"no {what} within {timeout} s; sim_node log:\n{self.processes.log(self.process)}"
            )
            self.executor.spin_once(timeout_sec=0.02)

    def status(self, goal_id, *states, timeout=20.0):
        self.wait_for(
            lambda: any(s["id"] == goal_id and s["state"] in states for s in self.statuses),
            timeout,
            f"status {states} of goal {goal_id}",
        )
        return next(s for s in self.statuses if s["id"] == goal_id and s["state"] in states)

    def next_id(self):
        return max(s["id"] for s in self.statuses) + 1 if self.statuses else 1

    def send_trajectory(self, times, positions, velocities=None, names=NAMES, stamp=0.0):
        msg = JointTrajectory(joint_names=list(names))
        set_time(msg.header.stamp, stamp)
        for i, (t, q) in enumerate(zip(times, positions)):
            point = JointTrajectoryPoint(positions=[float(x) for x in q])
            set_time(point.time_from_start, t)
            if velocities is not None:
                point.velocities = [float(v) for v in velocities[i]]
            msg.points.append(point)
        self.trajectory_pub.publish(msg)

    def send_command(self, values):
        self.command_pub.publish(Float64MultiArray(data=[float(v) for v in values]))

    def position(self):
        return np.array(self.states[-1].position)


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_joint_states_rate_names_initial_position_and_robot_description(processes, ros_node):
    sim = Sim(processes, ros_node)  # the defaults: real time
    first = len(sim.states)
    sim.wait_for(lambda: len(sim.states) >= first + 200, 30.0, "200 joint states")
    window = sim.states[first:]
    # By the stamps: how often the node publishes, whatever delays this process on a busy machine.
    stamps = np.array([stamp(m) for m in window])
    stamp_rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert 90.0 < stamp_rate < 110.0, stamp_rate
    assert abs(stamps[-1] - time.time()) < 10.0 and not sim.clocks  # wall-clock stamps, no /clock
    for msg in window:
        assert list(msg.name) == NAMES
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 7
    np.testing.assert_allclose(sim.position(), Q_SEED, atol=1e-9)
    assert sim.statuses[0] == {"state": "idle", "reason": "", "stamp": 0.0, "id": 0}

    descriptions = []  # a late subscriber still gets the description (transient local)
    ros_node.create_subscription(String, "/robot_description", descriptions.append, sim.latched)
    sim.wait_for(lambda: descriptions, 10.0, "robot description")
    assert descriptions[0].data == urdf_path().read_text()


def test_trajectory_is_tracked_closely(processes, ros_node):
    sim = Sim(processes, ros_node, publish_clock=True)  # joint states stamped with sim time
    duration, period = 2.0, 0.02
    times = np.arange(0.0, duration + 1e-9, period)
    delta = np.array([0.3, -0.3, 0.0, 0.3, 0.0, -0.3, 0.0])
    s = 0.5 * (1.0 - np.cos(np.pi * times / duration))
    positions = Q_SEED + np.outer(s, delta)
    velocities = np.outer(0.5 * np.pi / duration * np.sin(np.pi * times / duration), delta)
    # Start on the joint states' 10 ms grid, so that every other state falls on a waypoint.
    start = math.ceil((stamp(sim.states[-1]) + 0.5) / 0.01) * 0.01
    goal = sim.next_id()
    sim.send_trajectory(times, positions, velocities, stamp=start)
    executing = sim.status(goal, "executing")
    assert f"from sim time {start:.6f} s" in executing["reason"], executing
    succeeded = sim.status(goal, "succeeded", timeout=30.0)
    sim.wait_for(
        lambda: stamp(sim.states[-1]) > succeeded["stamp"] + 0.2, 10.0, "settled joint states"
    )

    waypoint_error, path_error = [], []
    for msg in sim.states:
        t = stamp(msg) - start
        if t < -1e-9:
            assert np.abs(np.array(msg.position) - Q_SEED).max() < 1e-6  # held until the stamp
        elif t <= duration:
            reference = np.array([np.interp(t, times, positions[:, j]) for j in range(7)])
            path_error.append(np.abs(np.array(msg.position) - reference).max())
            if abs(t / period - round(t / period)) < 1e-6:
                waypoint_error.append(path_error[-1])
    final_error = np.abs(sim.position() - positions[-1]).max()
    ticks = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in sim.states[-100:]}
    sim.wait_for(
        lambda: ticks <= {(c.clock.sec, c.clock.nanosec) for c in sim.clocks},
        5.0,
        "/clock at the joint states' sim times",
    )
    assert len(waypoint_error) > 0.9 * len(times), len(waypoint_error)
    assert max(waypoint_error) < 2e-3 and max(path_error) < 2e-3
    assert final_error < 5e-4
    assert succeeded["stamp"] >= start + duration
    print(
        f"\ntracking: max error {max(waypoint_error) * 1e3:.3f} mrad at the waypoints, "
        f"{max(path_error) * 1e3:.3f} mrad along the path; {final_error * 1e3:.4f} mrad at "
        f"{stamp(sim.states[-1]) - start - duration:.2f} s after the end; succeeded "
        f"{succeeded['stamp'] - start - duration:.3f} s after the end"
    )


def test_invalid_goals_are_rejected_without_motion(processes, ros_node):
    sim = Sim(processes, ros_node, real_time_factor=0.0, publish_clock=True)
    good = [Q_SEED, Q_SEED + 0.05]
    beyond = [Q_SEED, np.r_[Q_SEED[:1], 2.2, Q_SEED[2:]]]
    invalid = [
        (
            {"times": [0.5, 1.0], "positions": good, "names": NAMES[:6] + ["iiwa_joint_8"]},
            "missing ['iiwa_joint_7'], unknown ['iiwa_joint_8']",
        ),
        ({"times": [0.5, 1.0], "positions": [Q_SEED, np.r_[Q_SEED[:6], math.nan]]}, "not finite"),
        ({"times": [0.5, 0.5], "positions": good}, "times must increase strictly"),
        (
            {"times": [0.5, 1.0], "positions": beyond},
            "iiwa_joint_2 = 2.2 rad is beyond its limits",
        ),
        ({"times": [], "positions": []}, "no points"),
    ]
    for arguments, reason in invalid:
        goal = sim.next_id()
        sim.send_trajectory(**arguments)
        assert reason in sim.status(goal, "rejected")["reason"]
    for values, reason in (
        (Q_SEED[:6], "6 values, expected 7"),
        (np.r_[Q_SEED[:6], math.inf], "not finite"),
        (np.r_[Q_SEED[:6], 3.1], "iiwa_joint_7 = 3.1 rad is beyond its limits"),
    ):
        goal = sim.next_id()
        sim.send_command(values)
        assert reason in sim.status(goal, "rejected")["reason"]
    sim.wait_for(lambda: stamp(sim.states[-1]) > 1.0, 10.0, "1 s of sim time")
    assert max(np.abs(np.array(m.position) - Q_SEED).max() for m in sim.states) < 1e-4

    # A rejected goal leaves the current one running (30 s of sim time: long enough at any speed).
    running = sim.next_id()
    sim.send_trajectory([30.0], [Q_SEED + 0.05])
    sim.status(running, "executing")
    sim.send_trajectory(**invalid[0][0])
    sim.status(running + 1, "rejected")
    done = sim.status(running, "succeeded", timeout=30.0)
    assert not any(s["state"] == "preempted" for s in sim.statuses)
    sim.wait_for(lambda: stamp(sim.states[-1]) >= done["stamp"], 10.0, "joint state after success")
    np.testing.assert_allclose(sim.position(), Q_SEED + 0.05, atol=1e-4)


def test_position_command_preempts_and_moves_to_the_set_point(processes, ros_node):
    initial = np.array([0.0, 0.3, 0.0, -1.2, 0.0, 0.8, 0.0])
    sim = Sim(
        processes, ros_node, real_time_factor=0.0, publish_clock=True, initial_positions=initial
    )
    np.testing.assert_allclose(sim.states[0].position, initial, atol=1e-9)
    slow = sim.next_id()
    sim.send_trajectory([100.0], [-initial])
    sim.status(slow, "executing")
    target = initial + np.array([0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])
    sim.send_command(target)
    assert sim.status(slow, "preempted")["reason"] == f"replaced by goal {slow + 1}"
    sim.status(slow + 1, "executing")
    done = sim.status(slow + 1, "succeeded")
    sim.wait_for(lambda: stamp(sim.states[-1]) >= done["stamp"], 10.0, "joint state after success")
    np.testing.assert_allclose(sim.position(), target, atol=1e-4)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_stops_the_node_cleanly(processes, ros_node, sig):
    sim = Sim(processes, ros_node, real_time_factor=0.0)  # the physics thread at full speed
    sim.process.send_signal(sig)
    assert sim.process.wait(timeout=5.0) == 0, processes.log(sim.process)
    assert "Traceback" not in processes.log(sim.process)
