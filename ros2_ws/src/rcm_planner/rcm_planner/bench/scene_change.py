"""`rcm bench`'s run-time scene part: what a scene change costs before planner_node answers it
(RcmPlanner.with_scene: the node installs the new planner before its response, so the change is in
force for the very next request), and that the next request plans in the new scene.

Changes timed: a sphere added to seed_patient (at the goal's link 6), and the mesh torso of
seed_patient_mesh moved by a few millimetres (its tree, grid and port checkers made again)."""

from __future__ import annotations

import statistics
import time

import numpy as np

from iiwa_needle_description import Shape

from ..core import PlanRequest, RcmPlanner
from ..core.planning_scene import Operation, SceneChange

# At the goal's link 6, clear of the start: the goal is then refused, naming it.
BLOCKING = {"name": "bump", "type": "sphere", "center": [0.323, 0.412, 0.864], "radius": 0.04}
MESH_SHIFT = np.array([0.0, 0.003, -0.002])  # m: start and goal stay within the RCM tolerance


def _timed_change(planner: RcmPlanner, changes_of, repeats: int) -> tuple[float, RcmPlanner]:
    """Median seconds of planner.with_scene(planner.scene.applied(changes_of(k))) over k <
    repeats (each change its own: nothing of an earlier one to reuse), and the last planner."""
    times, changed = [], planner
    for k in range(repeats):
        started = time.perf_counter()
        changed = planner.with_scene(planner.scene.applied(changes_of(k)))
        times.append(time.perf_counter() - started)
    return statistics.median(times), changed


def _added_sphere(planner: RcmPlanner, repeats: int) -> dict:
    def added(k: int) -> list[SceneChange]:
        radius = BLOCKING["radius"] * (1.0 + 1e-3 * k)
        return [
            SceneChange(
                Operation.ADD, "bump", shape=Shape.from_dict({**BLOCKING, "radius": radius})
            )
        ]

    seconds, blocked = _timed_change(planner, added, repeats)
    problem = planner.problem
    answer = blocked.plan(PlanRequest(start=problem.start, goal=problem.goal, seed=1))
    return {
        "scene": problem.name,
        "change": "add a sphere",
        "seconds": seconds,
        "next_request_in_new_scene": (not answer.success) and "bump" in answer.message,
    }


def _mesh_move(planner: RcmPlanner, repeats: int) -> dict:
    torso = next(o.shape for o in planner.scene.obstacles if o.is_patient)

    def moved(k: int) -> list[SceneChange]:
        position = torso.position + MESH_SHIFT * (1.0 + 1e-3 * (k - repeats + 1))
        return [
            SceneChange(Operation.MOVE, torso.name, position=position, rotation=torso.rotation)
        ]

    seconds, carried = _timed_change(planner, moved, repeats)
    problem = planner.problem
    answer = carried.plan(PlanRequest(start=problem.start, goal=problem.goal, seed=1))
    port = planner.default_constraint.point + MESH_SHIFT  # the last change's
    follows = answer.success and bool(np.allclose(carried.default_constraint.point, port))
    return {
        "scene": problem.name,
        "change": "move the mesh torso",
        "seconds": seconds,
        "next_request_in_new_scene": follows,
    }


def scene_changes(primitive_planner: RcmPlanner, mesh_planner: RcmPlanner, repeats: int) -> list:
    """The changes' medians over `repeats` and whether the next request planned in them."""
    return [_added_sphere(primitive_planner, repeats), _mesh_move(mesh_planner, repeats)]


def scene_change_sentence(changes: list[dict], target: float) -> str:
    """The report's sentence, from the numbers."""
    parts = [
        f"{c['change']} to `{c['scene']}` {c['seconds'] * 1e3:.3g} ms"
        + ("" if c["next_request_in_new_scene"] else " (the next request did NOT plan in it)")
        for c in changes
    ]
    worst = max(c["seconds"] for c in changes)
    held = all(c["next_request_in_new_scene"] for c in changes)
    return (
        "Scene changes (medians): "
        + "; ".join(parts)
        + f". planner_node makes the new planner before it responds, so the change is in force "
        f"when the response leaves (the target: within {target * 1e3:.0f} ms of it), and the "
        f"next request planned in it: {'yes' if held else 'NO'} for every change; the response "
        f"waits for the change, at most {worst * 1e3:.3g} ms here."
    )


MESH_SCENE = "seed_patient_mesh"
CHECK_TARGET, REQUEST_TARGET, CHANGE_TARGET = 5e-6, 3e-3, 10e-3  # s: the mesh scene's targets


def verdict(value: float, target: float) -> str:
    return "met" if value <= target else "MISSED"


def mesh_target_sentence(summary: dict) -> str | None:
    """The mesh scene's targets against the run's numbers (None without its parts)."""
    micro = summary.get("micro", {}).get(MESH_SCENE, {}).get("configuration check, batched")
    connect = summary["scenes"].get(MESH_SCENE, {}).get("ours", {}).get("summaries", {})
    whole = connect.get("rrt_connect", {}).get("planning_time")
    if micro is None or whole is None:
        return None
    check, request = micro["kernel"], whole["median"]
    check_verdict = verdict(check, CHECK_TARGET)

    return (
        f"`{MESH_SCENE}` (the torso as 5,120 triangles): a configuration check with every row "
        f"{check * 1e6:.2g} us (target {CHECK_TARGET * 1e6:.0f} us: {check_verdict}), "
        f"rrt_connect's whole request {request * 1e3:.3g} ms (target "
        f"{REQUEST_TARGET * 1e3:.0f} ms: {verdict(request, REQUEST_TARGET)})."
    )


def mesh_lines(summary: dict) -> list[str]:
    """The mesh scene's targets and the scene changes, as report lines (none without them)."""
    lines = [] if (target := mesh_target_sentence(summary)) is None else [target, ""]
    if changes := summary.get("scene_changes"):
        lines += [scene_change_sentence(changes, CHANGE_TARGET), ""]
    return lines
