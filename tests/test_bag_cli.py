"""`rcm inspect` on a bag (topics, RCM and joint tracking errors of the execution) and the clear
errors of `rcm inspect`, `rcm replay` and `rcm bag` for bad input."""

import numpy as np
import pytest
from bag_helpers import T0, rcm, stamp_of, topic, write_sample
from rclpy.serialization import serialize_message

from rcm_planner.bag import BagReader, BagWriter


def test_inspect_reports_topics_rcm_and_tracking_errors(tmp_path, capsys):
    from builtin_interfaces.msg import Duration
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from rcm_planner.bag.inspection import execution
    from rcm_planner.bag.sessions import Port
    from rcm_planner.core import JOINT_NAMES, RobotModel, load_problem, tool_geometry

    problem = load_problem("seed_strict")
    writer = BagWriter(tmp_path / "run")
    writer.add_topic(topic("/joint_states", "sensor_msgs/msg/JointState"))
    writer.add_topic(topic("/iiwa/active_trajectory", "trajectory_msgs/msg/JointTrajectory"))
    start, goal, offset = problem.start, problem.goal, np.array([0, 0, 0, 0.02, 0, 0, 0])
    reference = JointTrajectory(
        joint_names=JOINT_NAMES[::-1],
        points=[  # another joint order
            JointTrajectoryPoint(
                positions=list((start + s * (goal - start))[::-1]),
                time_from_start=Duration(sec=int(2 * s), nanosec=round(2e9 * s) % 1_000_000_000),
            )
            for s in np.linspace(0, 1, 5)
        ],
    )
    reference.header.stamp = stamp_of(T0 + 500_000_000)  # when the simulator started it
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
    data, port = RobotModel().create_data(), problem.constraint.point
    rcm_errors = [tool_geometry(*data.tool(q), port).rcm_distance for q in executed]
    result = execution(BagReader(tmp_path / "run"), Port(port, 0.01))
    # No /rcm_planner/plan_info: phases unknown, every joint state while executing is judged.
    assert (len(result.trajectories), result.samples) == (1, len(executed))
    assert not result.phases_known and result.rcm_max == pytest.approx(max(rcm_errors))
    assert (result.rcm_mean, result.tracking_max) == pytest.approx((np.mean(rcm_errors), 0.02))
    assert result.tracking_mean == pytest.approx(0.02 / 7)
    assert result.worst_joint == "iiwa_joint_4"
    assert rcm(["inspect", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "/joint_states" in out and "sensor_msgs/msg/JointState" in out and "300" in out
    assert "duration:  2.990 s" in out and f"max {max(rcm_errors) * 1e3:.3f} mm" in out
    assert "joint tracking (against each trajectory as the simulator executed it" in out
    assert "max 20.000 mrad (iiwa_joint_4)" in out and "phases unknown" in out
    assert "scene:     seed_patient (the planner's default; the bag names none" in out


def test_cli_gives_clear_errors_for_bad_input(tmp_path, capsys):
    write_sample(tmp_path / "bag")
    assert rcm(["inspect", str(tmp_path / "nothing")]) == 1
    assert rcm(["inspect", str(tmp_path / "bag"), "--problem", "no_such_problem"]) == 2
    assert rcm(["replay", str(tmp_path / "bag"), "--rate", "0"]) == 2
    assert rcm(["replay", str(tmp_path / "bag"), "--start-offset", "99"]) == 2
    assert (
        rcm(["replay", str(tmp_path / "bag"), "--topics", "/nope", "--wait-for-subscribers", "0"])
        == 2
    )
    errors = capsys.readouterr().err
    assert "not a bag directory" in errors and "no_such_problem" in errors and "--rate" in errors
    assert "past the end" in errors and "not in the bag: /nope" in errors
    with pytest.raises(SystemExit):
        rcm(["bag"])  # a maintenance command is required
