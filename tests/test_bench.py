"""`rcm bench`: outputs exist and are well-formed (never its times), and the pieces that make its
comparison fair: the OMPL constraint is our residual, the scaling obstacles leave the path free."""
import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from rcm_planner import bench, bench_plots
from rcm_planner.core import RobotData, RobotModel, load_problem, rcm_residual, rcm_residual_jacobian

HAVE_OMPL = importlib.util.find_spec("ompl") is not None


@pytest.fixture(scope="module")
def robot():
    return RobotModel()


def test_quick_run_writes_every_output(tmp_path):
    done = subprocess.run([sys.executable, "-m", "rcm_planner.cli", "bench", "--quick", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    report = json.loads((tmp_path / "bench.json").read_text())

    env = report["environment"]
    assert env["cpus"] >= 1 and env["python"] and env["versions"]["pin"] and env["date"]
    assert set(report["scenes"]) == {"seed_report", "seed_strict"}
    for scene in report["scenes"].values():
        ours = scene["ours"]
        assert set(ours["trials"]) == set(bench.OURS)
        for name, trials in ours["trials"].items():
            assert [t["seed"] for t in trials] == [1, 2, 3]
            assert 0.0 <= ours["summaries"][name]["success_rate"] <= 1.0
            for t in trials:
                if t["success"]:
                    for key in ("search_time", "planning_time", "nodes", "path_length", "raw_path_length",
                                "raw_distance_to_goal", "max_rcm_error", "raw_max_rcm_error"):
                        assert np.isfinite(t[key]) and t[key] >= 0.0, (name, key)
        if HAVE_OMPL:
            assert len(scene["ompl"]) == 16
            for entry in scene["ompl"].values():
                assert "skipped" in entry or len(entry["trials"]) == 3
    if HAVE_OMPL:
        # seed_report's raw start and goal lie off the manifold: no constrained space can run there
        skipped = {e["parameters"]["space_key"] for e in report["scenes"]["seed_report"]["ompl"].values()
                   if "skipped" in e}
        assert skipped == {"PJ", "AT", "TB"}
        assert report["scaling"]["ompl"]
    else:
        assert "ompl" in report["ompl_skipped"]

    scaling = report["scaling"]
    assert [row["value"] for row in scaling["tolerance_mm"]] == [10, 1]
    assert [row["value"] for row in scaling["obstacles"]] == [0, 8]
    assert len(load_problem(scaling["obstacles"][-1]["scene"]).obstacles) == 8
    assert load_problem(scaling["tolerance_mm"][-1]["scene"]).constraint.tolerance == pytest.approx(0.001)

    table = (tmp_path / "README_table.md").read_text()
    for heading in ("## seed_report", "## seed_strict", "## Scaling"):
        assert heading in table
    assert "| rrt_connect |" in table
    for stem in ("seed_report", "seed_strict"):
        for key, *_ in bench_plots.METRICS:
            png = tmp_path / f"{stem}_{key}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    assert (tmp_path / "scaling.png").read_bytes()[:4] == b"\x89PNG"


def test_scaling_spheres_are_near_the_path_but_off_it(robot):
    problem = load_problem(bench.SCALING_SCENE)
    spheres = bench.place_spheres(robot, problem, 4)
    assert len(spheres) == 4
    path = bench.reference_path(robot, problem)
    checker = bench.ValidityChecker(robot, problem.constraint, problem.checks, tuple(spheres))
    clearances = [checker.check(q).get("obstacles").value for q in path]
    assert min(clearances) >= 0.015
    assert min(clearances) < 0.1   # near: the spheres constrain something
    assert all(checker.check_edge(a, b).ok for a, b in zip(path[:-1], path[1:]))


@pytest.mark.skipif(not HAVE_OMPL, reason="ompl not installed (requirements/bench.txt)")
def test_ompl_constraint_is_our_residual(robot):
    from rcm_planner import bench_ompl
    problem = load_problem("seed_report")
    point = problem.constraint.point
    constraint = bench_ompl.RcmManifold(robot, point, 1e-7)
    assert (constraint.getAmbientDimension(), constraint.getCoDimension()) == (7, 2)
    data = RobotData(robot)
    q = problem.start
    assert constraint.distance(q) == pytest.approx(np.linalg.norm(rcm_residual(data, q, point)), abs=1e-12)
    projected = q.copy()
    assert constraint.project(projected)   # OMPL's Newton projection with our Jacobian converges
    assert np.linalg.norm(rcm_residual(data, projected, point)) <= 1e-7
    assert rcm_residual_jacobian(data, projected, point)[1].shape == (2, 7)
