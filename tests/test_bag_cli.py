"""`rcm inspect` on a bag (topics, RCM and joint tracking errors of the execution, the runs of
joint states beyond the tolerance through the port, --json) and the clear errors of `rcm inspect`,
`rcm replay` and `rcm bag` for bad input."""

import json

import numpy as np
import pytest
from bag_helpers import (
    T0,
    executed_trajectory,
    plan_info,
    rcm,
    stamp_of,
    topic,
    write_sample,
    write_session,
)
from rclpy.serialization import serialize_message

from rcm_planner.bag import BagReader, BagWriter
from rcm_planner.core import JOINT_NAMES, RobotModel, load_problem, tool_geometry

SCENE = load_problem("seed_patient")
Q, PORT, TOLERANCE = SCENE.start, SCENE.constraint.point, 0.01  # the start is on the port
JOINT_2 = np.eye(7)[1]  # 0.01 rad on joint 2 from Q: 4.6 mm of RCM error
DATA = RobotModel().create_data()


def rcm_error(q) -> float:
    return tool_geometry(*DATA.tool(q), PORT).rcm_distance


def test_inspect_reports_topics_rcm_and_tracking_errors(tmp_path, capsys):
    from sensor_msgs.msg import JointState

    from rcm_planner.bag.inspection import execution
    from rcm_planner.bag.sessions import Port

    problem = load_problem("seed_strict")
    writer = BagWriter(tmp_path / "run")
    writer.add_topic(topic("/joint_states", "sensor_msgs/msg/JointState"))
    writer.add_topic(topic("/iiwa/active_trajectory", "trajectory_msgs/msg/JointTrajectory"))
    start, goal, offset = problem.start, problem.goal, np.array([0, 0, 0, 0.02, 0, 0, 0])
    points = [(start + s * (goal - start))[::-1] for s in np.linspace(0, 1, 5)]
    # another joint order
    reference = executed_trajectory(500_000_000, np.linspace(0, 2, 5), points, JOINT_NAMES[::-1])
    writer.write("/iiwa/active_trajectory", serialize_message(reference), T0 + 520_000_000)
    executed = []
    for i in range(300):  # 100 Hz; moving from 0.5 s to 2.5 s, 0.02 rad off on joint 4 meanwhile
        since = 5_000_000 + 10_000_000 * i  # ns; never on a trajectory point
        moving = 500_000_000 <= since <= 2_500_000_000
        q = (
            start
            + np.clip((since * 1e-9 - 0.5) / 2, 0, 1) * (goal - start)
            + (offset if moving else 0)
        )
        state = JointState(name=JOINT_NAMES, position=list(q))
        state.header.stamp = stamp_of(T0 + since)
        writer.write(
            "/joint_states", serialize_message(state), T0 + since + 3_000_000
        )  # received later
        if moving:
            executed.append(q)
    writer.close()
    rcm_errors = [rcm_error(q) for q in executed]  # seed_strict's port is seed_patient's
    result = execution(BagReader(tmp_path / "run"), Port(PORT, 0.01))
    # No /rcm_planner/plan_info: phases unknown, every joint state while executing is judged.
    assert (len(result.trajectories), result.samples) == (1, len(executed))
    assert not result.phases_known and result.rcm_max == pytest.approx(max(rcm_errors))
    assert (result.rcm_mean, result.tracking_max) == pytest.approx((np.mean(rcm_errors), 0.02))
    assert result.tracking_mean == pytest.approx(0.02 / 7)
    assert result.worst_joint == "iiwa_joint_4"
    # seed_strict's motion, judged against seed_patient's port: beyond its 10 mm all along.
    assert min(rcm_errors) > 0.01
    assert rcm(["inspect", str(tmp_path / "run")]) == 4
    out = capsys.readouterr().out
    assert "/joint_states" in out and "sensor_msgs/msg/JointState" in out and "300" in out
    worst = max(rcm_errors) * 1e3
    assert [line for line in out.splitlines() if line.startswith("EXCEEDED")] == [
        "EXCEEDED 0.005-1.995 s into trajectory 1 (no plan on /rcm_planner/plan_info): RCM error "
        f"max {worst:.3f} mm > tolerance 10.00 mm by {worst - 10:.3f} mm (200 joint states)"
    ]
    assert "duration:  2.990 s" in out and f"max {max(rcm_errors) * 1e3:.3f} mm" in out
    assert "joint tracking (against each trajectory as the simulator executed it" in out
    assert "max 20.000 mrad (iiwa_joint_4)" in out and "phases unknown" in out
    assert "scene:     seed_patient (the planner's default; the bag names none" in out


def test_cli_gives_clear_errors_for_bad_input(tmp_path, capsys):
    write_sample(tmp_path / "bag")
    assert rcm(["inspect", str(tmp_path / "nothing")]) == 1
    assert rcm(["inspect", str(tmp_path)]) == 1  # the bag is below it
    (tmp_path / "notes.txt").write_text("not a bag")
    assert rcm(["replay", str(tmp_path / "notes.txt")]) == 1
    assert rcm(["inspect", str(tmp_path / "bag"), "--problem", "no_such_problem"]) == 2
    assert rcm(["replay", str(tmp_path / "bag"), "--rate", "0"]) == 2
    assert rcm(["replay", str(tmp_path / "bag"), "--start-offset", "99"]) == 2
    assert (
        rcm(["replay", str(tmp_path / "bag"), "--topics", "/nope", "--wait-for-subscribers", "0"])
        == 2
    )
    errors = capsys.readouterr().err
    assert f"{tmp_path / 'nothing'}: no such file or directory" in errors
    below = f"{tmp_path}: no .mcap file in this directory; the bags below it: {tmp_path / 'bag'}"
    assert below in errors
    assert "notes.txt: not a bag directory or .mcap file" in errors
    assert "no_such_problem" in errors and "--rate" in errors
    assert "past the end" in errors and "not in the bag: /nope" in errors
    with pytest.raises(SystemExit):
        rcm(["bag"])  # a maintenance command is required


# [ns since T0) and the offset on joint 2 [rad]: the approach (before the port crossing) and after
# the last trajectory, far off but not judged; elsewhere 0.01 rad (4.6 mm)
NOT_JUDGED = [(600_000_000, 1_600_000_000, 0.05), (4_200_000_000, 4_400_000_000, 0.05)]
BEYOND = [
    (2_000_000_000, 2_100_000_000, 0.03),  # the insertion, through the port
    (3_200_000_000, 3_300_000_000, 0.025),  # the PlanPath plan, twice
    (3_600_000_000, 3_650_000_000, 0.03),
]


def _session(path, beyond: bool) -> None:
    """An insertion by rrt_connect (5 points over 2 s, started at 0.5 s, through the port from
    1.2 s on), then a PlanPath plan by prm (3 points over 1 s, started at 3 s, through the port all
    along), both at Q; joint states at 100 Hz from 5 ms to 4.495 s, off by the offsets."""
    plans = [
        plan_info(5, 2.0, 1.2, PORT, TOLERANCE, planner="rrt_connect"),
        plan_info(3, 1.0, -1.0, PORT, TOLERANCE, (("rcm_motion", 0.0),), "prm"),
    ]
    trajectories = [
        executed_trajectory(500_000_000, np.arange(5) * 0.5, [Q] * 5, JOINT_NAMES),
        executed_trajectory(3_000_000_000, np.arange(3) * 0.5, [Q] * 3, JOINT_NAMES),
    ]
    stretches = NOT_JUDGED + BEYOND * beyond
    states = []
    for since in range(5_000_000, 4_500_000_000, 10_000_000):
        offset = next((o for low, high, o in stretches if low <= since < high), 0.01)
        states.append((since, Q + offset * JOINT_2))
    write_session(path, plans, trajectories, states, JOINT_NAMES)


# m: the RCM error of each offset, beyond the tolerance from 0.025 rad on
ERROR = {offset: rcm_error(Q + offset * JOINT_2) for offset in (0.01, 0.025, 0.03, 0.05)}
# The runs of BEYOND: trajectory, named, from, to [s since its start], max error [m], joint states
RUNS = [
    (1, "insertion, rrt_connect", 1.505, 1.595, ERROR[0.03], 10),
    (2, "plan, prm", 0.205, 0.295, ERROR[0.025], 10),
    (2, "plan, prm", 0.605, 0.645, ERROR[0.03], 5),
]


def test_inspect_flags_each_run_beyond_the_tolerance_through_the_port(tmp_path, capsys):
    assert ERROR[0.01] < TOLERANCE < ERROR[0.025] < ERROR[0.03] < ERROR[0.05]
    _session(tmp_path / "run", beyond=True)
    assert rcm(["inspect", str(tmp_path / "run")]) == 4
    lines = capsys.readouterr().out.splitlines()
    summary = next(k for k, line in enumerate(lines) if "the needle is through the port (" in line)
    exceeded = [line for line in lines if line.startswith("EXCEEDED")]
    assert exceeded == lines[summary + 1 : summary + 1 + len(RUNS)]  # right after the summary
    assert exceeded == [
        f"EXCEEDED {start:.3f}-{end:.3f} s into trajectory {number} ({named}): RCM error max "
        f"{worst * 1e3:.3f} mm > tolerance 10.00 mm by {worst * 1e3 - 10:.3f} mm ({count} joint "
        "states)"
        for number, named, start, end, worst, count in RUNS
    ]


def test_inspect_json_says_the_same(tmp_path, capsys):
    _session(tmp_path / "run", beyond=True)
    assert rcm(["inspect", str(tmp_path / "run"), "--json"]) == 4
    found = json.loads(capsys.readouterr().out)
    assert found["exceeded"] == [
        {
            "trajectory": number,
            "start": pytest.approx(start),
            "end": pytest.approx(end),
            "max_error": pytest.approx(worst),
            "tolerance": TOLERANCE,
            "joint_states": count,
        }
        for number, _, start, end, worst, count in RUNS
    ]
    trajectories = found["trajectories"]
    assert [(t["number"], t["kind"], t["planner"], t["through_port"]) for t in trajectories] == [
        (1, "insertion", "rrt_connect", [1.2, 2.0]),
        (2, "plan", "prm", [0.0, 1.0]),
    ]
    assert [t["duration"] for t in trajectories] == pytest.approx([2.0, 1.0])
    assert [t["rcm_max"] for t in trajectories] == pytest.approx([ERROR[0.03]] * 2)
    assert [t["tolerance"] for t in trajectories] == [TOLERANCE] * 2
    # The approach counts for the tracking (the trajectories hold Q), not for the RCM error.
    assert [t["tracking_max"] for t in trajectories] == pytest.approx([0.05, 0.03])
    assert [found[key] for key in ("scene", "phases_known", "joint_states")] == [
        "seed_strict",
        True,
        200 + 100,  # 0.505-2.495 s and 3.005-3.995 s
    ]
    assert found["rcm"] == {
        "joint_states": 80 + 100,  # 1.705-2.495 s and 3.005-3.995 s
        "max": pytest.approx(ERROR[0.03]),
        "mean": pytest.approx((15 * ERROR[0.03] + 10 * ERROR[0.025] + 155 * ERROR[0.01]) / 180),
        "tolerances": [TOLERANCE],
    }
    assert found["tracking"]["max"] == pytest.approx(0.05)
    assert found["tracking"]["worst_joint"] == "iiwa_joint_2"


def test_a_session_within_the_tolerance_through_the_port_exits_0(tmp_path, capsys):
    _session(tmp_path / "run", beyond=False)  # 22 mm off in the approach and after, not judged
    assert rcm(["inspect", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "EXCEEDED" not in out
    assert f"max {ERROR[0.01] * 1e3:.3f} mm, mean" in out
    assert rcm(["inspect", str(tmp_path / "run"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["exceeded"] == []


def test_a_bag_without_trajectories_is_judged_all_along(tmp_path, capsys):
    offsets = [0.01] * 100 + [0.03] * 50 + [0.01] * 50  # 100 Hz from 5 ms
    states = [(5_000_000 + 10_000_000 * i, Q + o * JOINT_2) for i, o in enumerate(offsets)]
    write_session(tmp_path / "run", [], [], states, JOINT_NAMES)
    assert rcm(["inspect", str(tmp_path / "run")]) == 4
    worst = ERROR[0.03] * 1e3
    assert [line for line in capsys.readouterr().out.splitlines() if "EXCEEDED" in line] == [
        "EXCEEDED 1.000-1.490 s after the first joint state (no trajectory): RCM error max "
        f"{worst:.3f} mm > tolerance 10.00 mm by {worst - 10:.3f} mm (50 joint states)"
    ]
