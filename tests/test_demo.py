"""The main job end to end: `rcm demo` brings everything up, inserts the needle through the port,
plans with every planner, executes in MuJoCo, retracts, records, and writes its report."""

import json
import subprocess

import imageio_ffmpeg
import numpy as np
from rosbags.highlevel import AnyReader

from rcm_planner.bag.reader import BagReader
from rcm_planner.bringup import executable
from rcm_planner.core import JOINT_NAMES, RcmPlanner, RobotModel, load_problem, tool_geometry
from rcm_planner.demo.comparison import COMPARISON_SEEDS, STARS
from rcm_planner.demo.report import DEMO_PLANNERS, safety_margins
from rcm_planner.demo.summary import readme_excerpt


def check_comparison(out):
    """The planners' medians over seeds: the star planners' search paths shorter than RRT's, the
    report saying so, and the summary the README's block is made from."""
    rows = {r["planner"]: r for r in json.loads((out / "comparison.json").read_text())}
    assert list(rows) == list(DEMO_PLANNERS) and rows["rrt"]["seeds"] == list(COMPARISON_SEEDS)
    for name in STARS:
        assert rows[name]["search_cost"] < rows["rrt"]["search_cost"], rows
        assert rows[name]["iterations"] > rows[name]["first_solution_iteration"]
    assert "RRT* and Informed RRT* find shorter paths than RRT" in (out / "results.md").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["comparison"] == list(rows.values()) and summary["star"]["goal_bias"] > 0
    assert "find shorter paths" in readme_excerpt(summary)


def test_demo_runs_and_writes_its_report(tmp_path):
    out = tmp_path / "demo"
    run = subprocess.run(
        [str(executable("rcm_planner", "rcm")), "demo", "--out", str(out)],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=400,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    rows = json.loads((out / "results.json").read_text())
    assert [r["planner"] for r in rows] == ["rrt", "rrt_star", "informed_rrt_star", "rrt_connect"]
    tolerance = load_problem("seed_strict").constraint.tolerance
    for row in rows:
        assert 0 < row["max_executed_rcm_error"] <= tolerance
        assert row["tracking_error"] < 5e-3 and row["samples"] > 50
    assert (out / "results.md").read_text().count("\n| ") >= 5
    check_comparison(out)
    for name in ["rcm_error.png", *(f"motion_{r['planner']}.png" for r in rows)]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    runs = json.loads((out / "insertion.json").read_text())
    assert [r["run"] for r in runs] == ["insertion", "retraction"]
    assert [p["name"] for p in runs[0]["phases"]] == ["approach", "insertion", "rcm_motion"]
    assert [p["name"] for p in runs[1]["phases"]] == ["retraction", "departure"]
    for run in runs:
        assert run["outside_or_through_port"], run["first_violation"]
        assert (
            run["samples_inserted"] > 100
            and 0 < run["max_executed_rcm_error_inserted"] <= tolerance
        )
    assert "Insertion and retraction through the port" in (out / "results.md").read_text()
    for name in ("insertion.png", "retraction.png", "port_map.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    port_map = json.loads((out / "port_map.json").read_text())
    assert port_map["resolution"] == 0.04 and 0 < port_map["insertable"] < len(port_map["points"])
    assert "Port reachability map" in (out / "results.md").read_text()
    margins = (out / "results.md").read_text().split("Safety margins to the ")[1].split("\n")[0]
    least = [float(m.split(" mm")[0]) for m in margins.split("at least ")[1:]]
    assert len(least) == 2 and min(least) > 0.0, margins  # the watchdog never had to stop it
    print(f"\nSafety margins to the {margins}")
    for run in rows + runs:
        check_video(out, run)
    counts = BagReader(out / "bag").counts
    assert counts["/joint_states"] > 500 and counts["/iiwa/active_trajectory"] >= 6
    assert counts["/rcm_planner/trajectory"] >= 6 and counts["/robot_description"] == 1
    assert counts["/tf"] == counts["/joint_states"] and counts["/tf_static"] >= 1
    recorded = executed_rcm_errors_from_bag(out / "bag")
    assert len(recorded) == len(rows), recorded
    for row, from_bag in zip(rows, recorded):
        assert from_bag <= tolerance, (row["planner"], from_bag)
        # The same motion, judged from the recorder's copy of the joint states (one 10 ms sample
        # at the peak may differ between the demo's subscription and the recorder's).
        assert abs(from_bag - row["max_executed_rcm_error"]) < 5e-5, (row, from_bag)


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def executed_rcm_errors_from_bag(bag) -> list[float]:
    """Per seed motion (start to goal) the simulator executed, read back with rosbags: the worst
    RCM error (Pinocchio) of the recorded joint states from its start stamp until 0.3 s after its
    last point."""
    problem = RcmPlanner().problem
    motions, states = [], []
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            if connection.topic == "/joint_states":
                index = [list(message.name).index(name) for name in JOINT_NAMES]
                states.append((_stamp(message.header), np.asarray(message.position)[index]))
            elif connection.topic == "/iiwa/active_trajectory":
                motions.append(seed_motion_window(message, problem))
    data = RobotModel().create_data()
    errors = []
    for window in filter(None, motions):
        inside = [q for t, q in states if window[0] <= t <= window[1]]
        assert len(inside) > 50, (window, len(inside))
        point = problem.constraint.point
        errors.append(max(tool_geometry(*data.tool(q), point).rcm_distance for q in inside))
    return errors


def seed_motion_window(trajectory, problem) -> tuple[float, float] | None:
    """(start, end + 0.3 s) of a trajectory from the problem's start to its goal (the seed
    planners stop within their goal radius), else None."""
    index = [list(trajectory.joint_names).index(name) for name in JOINT_NAMES]
    first, last = (np.asarray(trajectory.points[k].positions)[index] for k in (0, -1))
    if np.abs(first - problem.start).max() > 1e-3 or np.linalg.norm(last - problem.goal) > 0.1:
        return None
    duration = trajectory.points[-1].time_from_start
    started = _stamp(trajectory.header)
    return started, started + duration.sec + 1e-9 * duration.nanosec + 0.3


def check_video(out, run):
    """The run's MP4 exists, lasts its motion / speed (+-10 %), has the reported frame size, and
    its first frame shows something (not one flat colour)."""
    video = run["video"]
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out / video["file"]))
    expected = video["motion_seconds"] / video["speed"]
    assert abs(seconds - expected) <= 0.1 * expected, (video, seconds)
    assert run["duration"] <= video["motion_seconds"] <= run["duration"] + 5.0, video
    reader = imageio_ffmpeg.read_frames(str(out / video["file"]))
    meta = next(reader)
    assert list(meta["size"]) == video["size"] == [480, 360]
    width, height = meta["size"]
    first = np.frombuffer(next(reader), np.uint8).reshape(height, width, 3)
    reader.close()
    assert first.std() > 20 and len(np.unique(first.reshape(-1, 3), axis=0)) > 100


def _passing_report():
    from rcm_planner.demo import DEMO_PLANNERS, DemoReport

    problem = load_problem("seed_patient")
    rows = [{"planner": name, "max_executed_rcm_error": 0.004} for name in DEMO_PLANNERS]
    runs = [
        {
            "run": name,
            "max_executed_rcm_error_inserted": 0.001,
            "outside_or_through_port": True,
            "first_violation": "",
        }
        for name in ("insertion", "retraction")
    ]
    return DemoReport(problem, rows, runs, comparison=[{"planner": n} for n in DEMO_PLANNERS])


def test_the_demo_rule_fails_each_way_it_should():
    import math

    assert _passing_report().failures() == []
    cases = {
        "over": lambda r: r.rows[1].update(max_executed_rcm_error=0.0101),
        "nan": lambda r: r.runs[0].update(max_executed_rcm_error_inserted=math.nan),
        "entered": lambda r: r.runs[1].update(
            outside_or_through_port=False, first_violation="enters 12 mm off"
        ),
        "missing row": lambda r: r.rows.pop(2),
        "missing run": lambda r: r.runs.pop(),
        "stopped": lambda r: setattr(r, "failure", "rrt: NO_SOLUTION"),
        "no comparison": lambda r: r.comparison.clear(),
    }
    expected = {
        "over": "rrt_star",
        "nan": "insertion",
        "entered": "enters 12 mm off",
        "missing row": "informed_rrt_star",
        "missing run": "retraction",
        "stopped": "NO_SOLUTION",
        "no comparison": "the planner comparison",
    }
    for name, change in cases.items():
        report = _passing_report()
        change(report)
        reasons = report.failures()
        assert reasons and expected[name] in "; ".join(reasons), (name, reasons)


def test_the_safety_margins_name_the_closest_motions():
    rows = [
        {"planner": "rrt", "max_planned_rcm_error": 0.0095, "max_executed_rcm_error": 0.0094},
        {"planner": "rrt_connect", "max_planned_rcm_error": 2e-5, "max_executed_rcm_error": 3e-4},
    ]
    runs = [
        {
            "run": "insertion",
            "max_planned_rcm_error_inserted": 3e-5,
            "max_executed_rcm_error_inserted": 0.0096,
        }
    ]
    assert safety_margins(rows, runs, 0.01) == (
        "Safety margins to the 10.000 mm RCM tolerance: the planned trajectories kept at least "
        "0.500 mm (rrt, 9.500 mm), the measured motion at least 0.400 mm (insertion, 9.600 mm); "
        "the controller's watchdog stops a motion only beyond the tolerance."
    )
