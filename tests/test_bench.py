"""`rcm bench`: outputs exist and are well-formed (never its times), and the pieces that make its
comparison fair: the OMPL constraint is our residual, the scaling obstacles leave the path free."""

import json
import subprocess
import sys

import numpy as np
import pytest

from rcm_planner.bench import plots, runner, scenes, stats
from rcm_planner.core import (
    RobotData,
    RobotModel,
    ValidityChecker,
    load_problem,
    rcm_residual,
    rcm_residual_jacobian,
)


@pytest.fixture(scope="module")
def robot():
    return RobotModel()


TRIAL_FIGURES = (
    "search_time",
    "planning_time",
    "nodes",
    "path_length",
    "raw_path_length",
    "raw_distance_to_goal",
    "max_rcm_error",
    "raw_max_rcm_error",
    *stats.PHASE_KEYS,
)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """`rcm bench --quick` once. OMPL's side costs minutes even quick:
    test_one_ompl_trial_runs_on_our_problem runs it."""
    out = tmp_path_factory.mktemp("bench")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "rcm_planner.cli",
            "bench",
            "--quick",
            "--no-ompl",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return out, json.loads((out / "bench.json").read_text())


def test_quick_run_solves_every_scene_with_every_planner(quick_run):
    """What the bench finds, not only its format: a planner that stops solving, a trajectory
    that leaves the tolerance or a request with its own port that plans differently fails."""
    _, report = quick_run
    env = report["environment"]
    assert env["cpus"] >= 1 and env["python"] and env["versions"]["pin"] and env["date"]
    assert set(report["scenes"]) == set(runner.SCENES)
    assert "seed_patient_mesh" in runner.SCENES
    for scene, data in report["scenes"].items():
        ours, tolerance = data["ours"], load_problem(scene).constraint.tolerance
        assert set(ours["trials"]) == {*runner.OURS, runner.OWN_PORT, runner.NEW_PORT}
        for name, trials in ours["trials"].items():
            assert [t["seed"] for t in trials] == [1, 2, 3]
            assert ours["summaries"][name]["success_rate"] == 1.0, (scene, name, trials)
            for t in trials:
                for key in TRIAL_FIGURES:
                    assert np.isfinite(t[key]) and t[key] >= 0.0, (name, key)
                # the phases are parts of the whole request
                assert sum(t[key] for key in stats.PHASE_KEYS) <= t["planning_time"]
                assert t["max_rcm_error"] <= tolerance and t["raw_certified"], (scene, name, t)
        # the default port's value sent in the request is the same request
        same = [t["path_length"] for t in ours["trials"][runner.OWN_PORT]]
        assert same == [t["path_length"] for t in ours["trials"]["rrt_connect"]], scene
    assert report["ompl_skipped"] == "--no-ompl"


def test_quick_run_has_micro_benchmarks_harder_scenes_and_scaling(quick_run):
    _, report = quick_run
    for scene in ("seed_strict", "seed_patient", "seed_patient_mesh"):
        for call, times in report["micro"][scene].items():
            assert times["kernel"] > 0 and times["reference"] > 0, call
    changes = report["scene_changes"]
    assert [c["scene"] for c in changes] == ["seed_patient", "seed_patient_mesh"]
    assert all(c["next_request_in_new_scene"] and c["seconds"] > 0 for c in changes)
    hard = report["hard"]
    assert len(hard) == 4 and all(
        row["separation"] >= 1.5 and row["line_miss"] >= 0.05 for row in hard
    )
    for row in hard:
        problem = load_problem(row["path"])
        assert 0.002 <= problem.constraint.tolerance <= 0.010
        solving = ("rrt_connect", runner.OWN_PORT, runner.NEW_PORT, "rrt (projection)")
        for name in solving:  # the rejecting seed planners are not expected to (bench.hard)
            assert row["summaries"][name]["success_rate"] == 1.0, (row["scene"], name)
            assert row["summaries"][name]["phase_setup"]["median"] > 0.0
    scaling = report["scaling"]
    assert [row["value"] for row in scaling["tolerance_mm"]] == [10, 1]
    assert [row["value"] for row in scaling["obstacles"]] == [0, 8]
    assert len(load_problem(scaling["obstacles"][-1]["scene"]).obstacles) == 8
    assert load_problem(
        scaling["tolerance_mm"][-1]["scene"]
    ).constraint.tolerance == pytest.approx(0.001)


def test_quick_run_writes_the_report_and_figures(quick_run):
    out, _ = quick_run
    table = (out / "README_table.md").read_text()
    for heading in (
        "## seed_report",
        "## seed_strict",
        "## seed_patient",
        "## Scaling",
        "## Micro-benchmarks",
        "## Where the whole request goes",
        "## Harder scenes",
        "Scene changes (medians): add a sphere to `seed_patient`",
        "`seed_patient_mesh` (the torso as 5,120 triangles): a configuration check",
    ):
        assert heading in table
    assert "| rrt_connect |" in table and "- rrt_connect (new port) solved 4 of 4" in table
    for stem in ("seed_report", "seed_strict", "seed_patient"):
        assert f"- {stem}: a request with its own port takes" in table
    for stem in runner.SCENES:
        for key, *_ in plots.METRICS:
            png = out / f"{stem}_{key}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    assert (out / "scaling.png").read_bytes()[:4] == b"\x89PNG"


def test_scaling_spheres_are_near_the_path_but_off_it(robot):
    problem = load_problem(scenes.SCALING_SCENE)
    spheres = scenes.place_spheres(robot, problem, 4)
    assert len(spheres) == 4
    path = scenes.reference_path(robot, problem)
    checker = ValidityChecker(robot, problem.constraint, problem.checks, tuple(spheres))
    clearances = [checker.check(q).get("obstacles").value for q in path]
    assert min(clearances) >= 0.015
    assert min(clearances) < 0.1  # near: the spheres constrain something
    assert all(checker.check_edge(a, b).ok for a, b in zip(path[:-1], path[1:]))


def test_ompl_constraint_is_our_residual(robot):
    from rcm_planner.bench import ompl as bench_ompl

    problem = load_problem("seed_report")
    point = problem.constraint.point
    constraint = bench_ompl.RcmManifold(robot, point, 1e-7)
    assert (constraint.getAmbientDimension(), constraint.getCoDimension()) == (7, 2)
    data = RobotData(robot)
    q = problem.start
    assert constraint.distance(q) == pytest.approx(
        np.linalg.norm(rcm_residual(data, q, point)), abs=1e-12
    )
    projected = q.copy()
    assert constraint.project(projected)  # OMPL's Newton projection with our Jacobian converges
    assert np.linalg.norm(rcm_residual(data, projected, point)) <= 1e-7
    assert rcm_residual_jacobian(data, projected, point)[1].shape == (2, 7)


def test_one_ompl_trial_runs_on_our_problem():
    """OMPL (a pinned dependency) solves seed_strict with our constraint and checker, measured by
    our metrics; seed_report's raw ends are off the manifold, where no constrained space can
    start."""
    from rcm_planner.bench import ompl as bench_ompl

    planner = runner.make_planner("seed_strict", RobotModel())
    checker, p = runner.problem_checker(planner), planner.problem
    config = next(c for c in bench_ompl.CONFIGS if c.name == "ompl_AT_RRTConnect")
    (trial,) = bench_ompl.run_trials(
        checker, config, p.start, p.goal, p.goal_tolerance, [1], 5.0, 5.0
    )
    assert trial["success"] and trial["raw_max_rcm_error"] <= p.constraint.tolerance, trial
    report = runner.make_planner("seed_report", RobotModel())
    reasons = {
        c.space: bench_ompl.skip_reason(
            runner.problem_checker(report), c, report.problem.start, report.problem.goal
        )
        for c in bench_ompl.CONFIGS
    }
    assert all(reasons[space] for space in ("PJ", "AT", "TB")) and not reasons["RV"]
