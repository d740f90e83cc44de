"""The main job end to end: `rcm demo` brings everything up, inserts the needle through the port,
plans with every planner, executes in MuJoCo, retracts, records, and writes its report."""

import json
import subprocess

import imageio_ffmpeg
import numpy as np

from rcm_planner.bag.reader import BagReader
from rcm_planner.bringup import executable
from rcm_planner.core import load_problem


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
    for name in ("insertion.png", "retraction.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for run in rows + runs:
        check_video(out, run)
    counts = BagReader(out / "bag").counts
    assert counts["/joint_states"] > 500 and counts["/iiwa/active_trajectory"] >= 6
    assert counts["/rcm_planner/trajectory"] >= 6 and counts["/robot_description"] == 1
    assert counts["/tf"] == counts["/joint_states"] and counts["/tf_static"] >= 1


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
    return DemoReport(problem, rows, runs)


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
    }
    expected = {
        "over": "rrt_star",
        "nan": "insertion",
        "entered": "enters 12 mm off",
        "missing row": "informed_rrt_star",
        "missing run": "retraction",
        "stopped": "NO_SOLUTION",
    }
    for name, change in cases.items():
        report = _passing_report()
        change(report)
        reasons = report.failures()
        assert reasons and expected[name] in "; ".join(reasons), (name, reasons)
