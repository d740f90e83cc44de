"""The main job end to end: `rcm demo` brings everything up, plans with every planner, executes
in MuJoCo, records, and writes its report."""
import json
import subprocess

from rcm_planner.bringup import executable
from rcm_planner.bag.reader import BagReader
from rcm_planner.core import load_problem


def test_demo_runs_and_writes_its_report(tmp_path):
    out = tmp_path / "demo"
    run = subprocess.run([str(executable("rcm_planner", "rcm")), "demo", "--out", str(out)],
                         capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=240)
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
    counts = BagReader(out / "bag").counts
    assert counts["/joint_states"] > 500 and counts["/iiwa/joint_trajectory"] >= 4
    assert counts["/rcm_planner/trajectory"] >= 4 and counts["/robot_description"] == 1
