"""`rcm demo` (the main job): bring everything up with the needle outside the patient, insert it
through the port and move under the RCM to the seed's start, plan the seed problem with every
planner and execute each plan on the MuJoCo iiwa (back to the start between runs), retract the
needle out of the body and return home; record it all and report.

Writes out/demo/: results.md and results.json (the planners' table), insertion.json (the insertion
and retraction runs), rcm_error.png (executed RCM error over time per planner), motion_<planner>.png,
insertion.png and retraction.png (rendered strips of the executed motions with the patient), bag/
(the MCAP recording) and nodes.log (every node's output).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import sys
import threading
import time
from pathlib import Path

import numpy as np

from .bringup import Bringup, standard_nodes
from .core import RcmPlanner, body_entry_violation, tool_geometry

DEMO_PLANNERS = ("rrt", "rrt_star", "informed_rrt_star", "rrt_connect")
OUT = Path("out/demo")
RETURN_TOLERANCE = 2e-3   # rad: close enough to the start not to plan a return first


class JointStateLog:
    """Measured joint positions from /joint_states, with their arrival times."""

    def __init__(self, node, joint_names):
        from sensor_msgs.msg import JointState
        self._lock = threading.Lock()
        self._names = list(joint_names)
        self.samples: list[tuple[float, np.ndarray]] = []
        node.create_subscription(JointState, "/joint_states", self._on_state, 50)

    def _on_state(self, msg) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if all(name in index for name in self._names):
            q = np.array([msg.position[index[name]] for name in self._names])
            with self._lock:
                self.samples.append((time.monotonic(), q))

    def latest(self) -> np.ndarray | None:
        with self._lock:
            return self.samples[-1][1] if self.samples else None

    def between(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
        with self._lock:
            chosen = [(t, q) for t, q in self.samples if t0 <= t <= t1]
        if not chosen:
            return np.zeros(0), np.zeros((0, len(self._names)))
        return np.array([t for t, _ in chosen]) - t0, np.array([q for _, q in chosen])


def contour_error(measured: np.ndarray, reference: np.ndarray) -> float:
    """Max joint-space distance [rad] of measured configurations from the reference polyline."""
    worst = 0.0
    starts, ends = reference[:-1], reference[1:]
    along = ends - starts
    lengths = np.maximum(np.einsum("ij,ij->i", along, along), 1e-18)
    for q in measured:
        s = np.clip(np.einsum("ij,ij->i", q - starts, along) / lengths, 0.0, 1.0)
        worst = max(worst, float(np.min(np.linalg.norm(starts + s[:, None] * along - q, axis=1))))
    return worst


def _spin_until(executor, condition, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


class Demo:
    def __init__(self, out: Path, bringup: Bringup):
        import rclpy
        from .client import RcmPlannerClient
        self.out, self.bringup = out, bringup
        self.planner = RcmPlanner()   # the node's scene and checks, to judge the measured motion
        self.robot = self.planner.robot
        self.data = self.robot.create_data()
        self.problem = self.planner.problem
        rclpy.init()
        self.client = RcmPlannerClient("rcm_demo")
        self.executor = self.client._executor
        self.states = JointStateLog(self.client.node, self.robot.joint_names)

    def close(self) -> None:
        import rclpy
        self.client.destroy()
        rclpy.shutdown()

    def wait_ready(self, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while not self.client.wait_for_server(0.5):
            self.bringup.check_alive()
            if time.monotonic() > deadline:
                raise RuntimeError("the plan service did not come up")
        if not _spin_until(self.executor, lambda: self.states.latest() is not None, timeout):
            raise RuntimeError("no /joint_states from the simulator")

    def go_to_start(self) -> None:
        current = self.states.latest()
        if np.linalg.norm(current - self.problem.start) <= RETURN_TOLERANCE:
            return
        response = self.client.plan(goal=self.problem.start, planner="rrt_connect", seed=1, execute=True)
        if not response.success:
            raise RuntimeError(f"return to the start failed: {response.message}")

    def run(self, planner: str) -> dict:
        self.bringup.check_alive()
        self.go_to_start()
        began = time.monotonic()
        response = self.client.plan(start=self.problem.start, goal=self.problem.goal, planner=planner,
                                    seed=1, execute=True)
        ended = time.monotonic()
        _spin_until(self.executor, lambda: False, 0.3)   # the last joint states after the motion
        if not response.success:
            raise RuntimeError(f"{planner}: {response.message}")
        reference = np.array([p.positions for p in response.trajectory.points])
        times, measured = self.states.between(began, ended + 0.3)
        point = self.problem.constraint.point
        rcm = np.array([tool_geometry(*self.data.tool(q), point).rcm_distance for q in measured])
        metrics = response.metrics
        return {
            "planner": planner, "planning_time": metrics.planning_time, "nodes": metrics.nodes,
            "path_length": metrics.path_length, "distance_to_goal": metrics.distance_to_goal,
            "max_planned_rcm_error": metrics.max_rcm_error,
            "max_executed_rcm_error": float(rcm.max()) if len(rcm) else math.nan,
            "tracking_error": contour_error(measured, reference) if len(measured) else math.nan,
            "final_error": float(np.linalg.norm(measured[-1] - reference[-1])) if len(measured) else math.nan,
            "waypoints": metrics.waypoints,
            "duration": _seconds(response.trajectory.points[-1].time_from_start),
            "samples": len(measured),
            "_times": times.tolist(), "_rcm": rcm.tolist(), "_measured": measured.tolist(),
        }


    def hybrid(self, name: str, **request) -> dict:
        """An insertion or retraction (plan_insertion, executed), judged on the measured joint states:
        outside the body or through the port only, and the RCM error while the tip is inside."""
        self.bringup.check_alive()
        began = time.monotonic()
        response = self.client.plan_insertion(seed=1, execute=True, **request)
        ended = time.monotonic()
        _spin_until(self.executor, lambda: False, 0.3)
        if not response.success:
            raise RuntimeError(f"{name}: {response.message}")
        times, measured = self.states.between(began, ended + 0.3)
        on_axis = self.planner.checker(None, "on_axis")
        violations = [v for v in (body_entry_violation(on_axis, q, self.data) for q in measured) if v]
        body, point = self.planner.patient, self.problem.constraint.point
        tools = [self.data.tool(q) for q in measured]
        inside = [tool_geometry(base, tip, point).rcm_distance for base, tip in tools if body.depth_value(tip) < 1.0]
        return {"run": name, "phases": [{"name": n, "start": s} for n, s in zip(response.phase_names,
                                                                               response.phase_starts)],
                "planning_time": response.metrics.planning_time,
                "duration": _seconds(response.trajectory.points[-1].time_from_start),
                "port_crossing_time": response.port_crossing_time,
                "max_planned_rcm_error_inserted": response.metrics.max_rcm_error,
                "max_executed_rcm_error_inserted": max(inside) if inside else math.nan,
                "samples": len(measured), "samples_inserted": len(inside),
                "outside_or_through_port": not violations, "first_violation": violations[0] if violations else "",
                "_measured": measured.tolist()}


def hybrid_table(runs: list[dict]) -> str:
    lines = ["| run | phases (start [s]) | planning time [ms] | duration [s] | max planned RCM error while "
             "inserted [mm] | max executed RCM error while inserted [mm] | body entered only through the port |",
             "|---|---|---|---|---|---|---|"]
    for r in runs:
        phases = ", ".join(f"{p['name']} ({p['start']:.1f})" for p in r["phases"])
        lines.append(f"| {r['run']} | {phases} | {r['planning_time'] * 1e3:.1f} | {r['duration']:.1f} | "
                     f"{r['max_planned_rcm_error_inserted'] * 1e3:.3f} | "
                     f"{r['max_executed_rcm_error_inserted'] * 1e3:.3f} | "
                     f"{'yes' if r['outside_or_through_port'] else 'NO: ' + r['first_violation']} |")
    return "\n".join(lines)


def _seconds(duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def results_table(rows: list[dict]) -> str:
    lines = ["| planner | planning time [ms] | nodes | path length [rad] | distance to goal [rad] | "
             "max planned RCM error [mm] | max executed RCM error [mm] | tracking error [mrad] |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['planner']} | {r['planning_time'] * 1e3:.1f} | {r['nodes']} | {r['path_length']:.3f} | "
                     f"{r['distance_to_goal']:.2e} | {r['max_planned_rcm_error'] * 1e3:.3f} | "
                     f"{r['max_executed_rcm_error'] * 1e3:.3f} | {r['tracking_error'] * 1e3:.3f} |")
    return "\n".join(lines)


def plot_rcm_error(rows: list[dict], tolerance: float, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axis = plt.subplots(figsize=(8, 4.5))
    for r in rows:
        axis.plot(r["_times"], np.array(r["_rcm"]) * 1e3, label=r["planner"])
    axis.axhline(tolerance * 1e3, color="red", linestyle="--", label="tolerance")
    axis.set_xlabel("time since the plan request [s]")
    axis.set_ylabel("executed RCM error [mm]")
    axis.set_title("RCM error of the executed motion (measured /joint_states)")
    axis.set_yscale("symlog", linthresh=1e-3)
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main(args) -> int:
    out = Path(args.out)
    if (out / "bag").exists():   # the recorder never overwrites a bag: this run's replaces the last
        shutil.rmtree(out / "bag")
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    log = (out / "nodes.log").open("w")
    rows, runs, failure = [], [], ""
    with Bringup(log=log, echo=args.verbose) as bringup:
        demo = Demo(out, bringup)
        problem = demo.problem
        constraint = problem.constraint
        home = {"initial_positions": problem.home.tolist()}   # the needle outside the patient
        try:
            for name, command in standard_nodes(real_time_factor=1.0, record=True, bag_dir=str(out / "bag"),
                                                sim_params=home):
                bringup.start(name, command)
            demo.wait_ready()
            # From outside the body through the port, then under the RCM to the seed's start.
            runs.append(demo.hybrid("insertion", start=demo.states.latest(), goal=problem.start))
            _print_hybrid(runs[-1])
            for planner in DEMO_PLANNERS:
                row = demo.run(planner)
                rows.append(row)
                print(f"{planner:>18}: planned in {row['planning_time'] * 1e3:6.1f} ms, executed RCM error "
                      f"{row['max_executed_rcm_error'] * 1e3:.3f} mm, tracking {row['tracking_error'] * 1e3:.3f} mrad",
                      flush=True)
            # From the seed's goal out of the body along the needle's axis, and home.
            runs.append(demo.hybrid("retraction", retract=True, goal=problem.home))
            _print_hybrid(runs[-1])
        except (RuntimeError, TimeoutError) as error:
            failure = str(error)
        finally:
            demo.close()
    log.close()
    from iiwa_needle_description.render import render_strip
    spheres = [(constraint.point, constraint.tolerance, (1.0, 0.2, 0.2, 0.8)),
               (constraint.point, constraint.safety_radius, (0.2, 0.6, 1.0, 0.12))]
    report = f"# rcm demo: {problem.name}\n"
    if rows:
        table = results_table(rows)
        print("\n" + table)
        report += f"\n{table}\n"
        _write_json(out / "results.json", rows)
        plot_rcm_error(rows, constraint.tolerance, out / "rcm_error.png")
        goal_tip = demo.data.tool(problem.goal)[1]
        for r in rows:
            render_strip(np.array(r["_measured"]), out / f"motion_{r['planner']}.png",
                         [*spheres, (goal_tip, 0.008, (0.9, 0.2, 0.9, 0.9))], shapes=[o.shape for o in problem.obstacles])
    if runs:
        table = hybrid_table(runs)
        print("\n" + table)
        report += f"\n## Insertion and retraction through the port\n\n{table}\n"
        _write_json(out / "insertion.json", runs)
        for r in runs:
            render_strip(np.array(r["_measured"]), out / f"{r['run']}.png", spheres, frames=6,
                         shapes=[o.shape for o in problem.obstacles])
    (out / "results.md").write_text(report)
    print(f"\nwrote {out}/ in {time.monotonic() - started:.0f} s")
    over = [r["planner"] for r in rows if not r["max_executed_rcm_error"] <= constraint.tolerance]
    over += [r["run"] for r in runs if not r["max_executed_rcm_error_inserted"] <= constraint.tolerance]
    entered = [f"{r['run']}: {r['first_violation']}" for r in runs if not r["outside_or_through_port"]]
    if failure or len(rows) < len(DEMO_PLANNERS) or len(runs) < 2 or over or entered:
        why = failure or "; ".join(filter(None, [
            over and "executed RCM error over the tolerance for " + ", ".join(over),
            entered and "the body was entered beside the port: " + "; ".join(entered)]))
        print(f"rcm demo FAILED: {why}", file=sys.stderr)
        return 1
    return 0


def _write_json(path: Path, rows: list[dict]) -> None:
    """Without the "_" entries (the measured samples behind the plots)."""
    path.write_text(json.dumps([{k: v for k, v in r.items() if not k.startswith("_")} for r in rows], indent=1))


def _print_hybrid(run: dict) -> None:
    phases = " -> ".join(p["name"] for p in run["phases"])
    print(f"{run['run']:>18}: {phases} planned in {run['planning_time'] * 1e3:.1f} ms, executed {run['duration']:.1f} s, "
          f"RCM error while inserted {run['max_executed_rcm_error_inserted'] * 1e3:.3f} mm, body entered only "
          f"through the port: {'yes' if run['outside_or_through_port'] else 'NO'}", flush=True)


def add_command(subparsers) -> None:
    demo = subparsers.add_parser("demo", help="the main job: plan, execute in MuJoCo, record, report")
    demo.add_argument("--out", default=str(OUT))
    demo.add_argument("--verbose", action="store_true", help="show the nodes' output")
    demo.set_defaults(handler=main)
