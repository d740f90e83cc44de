"""sim_node: its default initial pose and its model's servo tuning (no ROS), and the node as a real
process over DDS (started as `ros2 run iiwa_sim sim_node` would)."""

import math
import signal
import time

import mujoco
import numpy as np
import pytest
from sim_helpers import LIMIT, NAMES, Q_SEED, Sim, stamp
from std_msgs.msg import String

from iiwa_needle_description import START_POSE, mjcf, named_pose, urdf_path
from iiwa_sim.settings import PARAMETERS
from rcm_planner.core import load_problem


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
    held = sim.next_id()
    sim.send_trajectory([100.0], [initial])  # holds the arm where it is for 100 s
    sim.status(held, "executing")
    # A set point further than the start tolerance (0.01 rad) from the arm is a step: refused.
    sim.send_command(initial + np.array([0.1, 0, 0, 0, 0, 0, 0]))
    refused = sim.status(held + 1, "rejected")["reason"]
    assert "position command is 0.1000 rad from the arm on iiwa_joint_1" in refused, refused
    assert "start tolerance 0.01 rad" in refused
    target = initial + np.array([0.008, -0.008, 0.008, 0.008, -0.008, 0.008, 0.008])
    sim.send_command(target)
    assert sim.status(held, "preempted")["reason"] == f"replaced by goal {held + 2}"
    sim.status(held + 2, "executing")
    done = sim.status(held + 2, "succeeded")
    sim.wait_for(lambda: stamp(sim.states[-1]) >= done["stamp"], 10.0, "joint state after success")
    np.testing.assert_allclose(sim.position(), target, atol=1e-4)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_stops_the_node_cleanly(processes, ros_node, sig):
    sim = Sim(processes, ros_node, real_time_factor=0.0)  # the physics thread at full speed
    sim.process.send_signal(sig)
    assert sim.process.wait(timeout=5.0) == 0, processes.log(sim.process)
    assert "Traceback" not in processes.log(sim.process)
