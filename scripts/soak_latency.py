"""Latency of the plan service as clients see it (call to response, as `ros2 service call` waits),
against the planning_time the node reports and the same requests planned offline; one client,
then several at once. Reported by scripts/soak.py, never asserted: speed is the benchmark's to
judge, on a quiet machine."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np
from rcl_interfaces.srv import ListParameters
from soak_checks import REQUEST_TIMEOUT, ClientContext, run_clients

from rcm_msgs.srv import PlanPath
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import PlanRequest, RcmConstraint, RcmPlanner
from rcm_planner.ros.conversions import constraint_from_msg, constraint_to_msg
from rcm_planner.ros.scene_conversions import Operation, scene_object

BUMP = "soak_bump"  # a sphere at the goal's link 6 of the default problem, clear of its start


def latency_requests(pairs, count: int, port: RcmConstraint | None = None) -> list:
    """`count` rrt_connect requests between the pairs, forwards and backwards; with `port`, each
    request carries it moved by i + 1 micrometres along each axis: a port the node has not met
    (its checkers are built within the request)."""
    requests = []
    for i in range(count):
        start, goal = pairs[i % len(pairs)] if i % 2 == 0 else pairs[i % len(pairs)][::-1]
        request = PlanPath.Request(
            planner="rrt_connect", start=start.tolist(), goal=goal.tolist(), seed=i + 1
        )
        if port is not None:
            request.rcm = constraint_to_msg(replace(port, point=port.point + (i + 1) * 1e-6))
        requests.append(request)
    return requests


def timed_calls(client: RcmPlannerClient, requests, offline: RcmPlanner | None = None) -> dict:
    """Each request's latency [s] and the planning_time [s] its answer reports; with `offline`,
    each request is also planned in this process right after its answer (interleaved, so that
    the machine's changing load weighs on both alike)."""
    latencies, planning_times, offline_times, failures = [], [], [], []
    for request in requests:
        started = time.perf_counter()
        response = client.call(request, timeout=REQUEST_TIMEOUT)
        latencies.append(time.perf_counter() - started)
        planning_times.append(response.metrics.planning_time)
        failures += [] if response.success else [f"latency request: {response.message}"]
        if offline is not None:
            offline_times.append(offline_planning_time(request, offline))
    return {
        "latencies": latencies,
        "planning_times": planning_times,
        "offline_times": offline_times,
        "failures": failures,
    }


def empty_round_trips(client: RcmPlannerClient, count: int) -> list[float]:
    """The floor under every answer: round trips [s] of an empty request to the same node's
    executor (its list_parameters service: no planning, a few bytes each way)."""
    node = client.node
    parameters = node.create_client(ListParameters, "/planner_node/list_parameters")
    try:
        if not parameters.wait_for_service(timeout_sec=10.0):
            return []
        times = []
        for _ in range(count):
            started = time.perf_counter()
            future = parameters.call_async(ListParameters.Request(depth=1, prefixes=["problem"]))
            client.spin_until(future, REQUEST_TIMEOUT)
            times.append(time.perf_counter() - started)
        return times
    finally:
        node.destroy_client(parameters)


def offline_planning_time(request: PlanPath.Request, planner: RcmPlanner) -> float:
    """The planning_time [s] of the same request planned in this process (the node's default
    settings)."""
    result = planner.plan(
        PlanRequest(
            planner=request.planner,
            start=np.array(request.start),
            goal=np.array(request.goal),
            constraint=constraint_from_msg(request.rcm),
            seed=request.seed,
        )
    )
    return result.metrics.planning_time


def scene_change_latency(client: RcmPlannerClient, problem, count: int) -> dict:
    """`count` times the sphere BUMP added, then removed (rcm_planner/apply_scene), each change
    followed at once by a plan from the problem's start to its goal: refused naming the sphere
    while it is there, solved once it is gone. Medians [ms] of the changes' round trips and of
    the following plan's answer after the change's response; how many plans saw their change."""
    request = PlanPath.Request(
        planner="rrt_connect", start=problem.start.tolist(), goal=problem.goal.tolist(), seed=1
    )
    added = scene_object(BUMP, shape="sphere", dimensions=[0.04], position=[0.323, 0.412, 0.864])
    removed = scene_object(BUMP, Operation.REMOVE)
    changes, answers, seen, failures = [], [], 0, []
    for _ in range(count):
        for change, blocked in ((added, True), (removed, False)):
            started = time.perf_counter()
            response = client.apply_scene(change)
            changes.append(time.perf_counter() - started)
            if not response.success:
                failures.append(f"scene change: {response.message}")
                continue
            responded = time.perf_counter()
            plan = client.call(request, timeout=REQUEST_TIMEOUT)
            answers.append(time.perf_counter() - responded)
            seen += (BUMP in plan.message and not plan.success) if blocked else plan.success
    return {
        "changes": len(changes),
        "change_round_trip_ms": 1e3 * statistics.median(changes),
        "next_answer_ms": 1e3 * statistics.median(answers) if answers else float("nan"),
        "planned_in_new_scene": int(seen),
        "failures": failures,
    }


def _medians_ms(calls: dict) -> dict:
    ms = 1e3
    return {
        "latency_ms": ms * statistics.median(calls["latencies"]),
        "planning_time_ms": ms * statistics.median(calls["planning_times"]),
        "offline_planning_time_ms": ms * statistics.median(calls["offline_times"]),
    }


def measure_latency(client, contexts: list[ClientContext], pairs, count: int) -> dict:
    """One client's `count` requests (after as many to warm up), the same requests each with a
    port the node has not met, then every context's `count` at once; medians in ms."""
    planner = RcmPlanner()
    requests = latency_requests(pairs, count)
    new_ports = latency_requests(pairs, count, planner.default_constraint)
    timed_calls(client, requests, planner)  # warm-up: a client's first requests pay discovery
    single, new = timed_calls(client, requests, planner), timed_calls(client, new_ports, planner)
    empty = empty_round_trips(client, count)
    results, _ = run_clients(contexts, lambda k, each: timed_calls(each, requests))
    scene = scene_change_latency(client, planner.problem, max(1, count // 5))
    failures = single["failures"] + new["failures"] + [f for r in results for f in r["failures"]]
    failures += scene["failures"]
    ms = 1e3
    return {
        "failures": failures,
        "requests": count,
        **_medians_ms(single),
        "new_port": _medians_ms(new),
        "empty_round_trip_ms": ms * statistics.median(empty) if empty else float("nan"),
        "concurrent_latency_ms": [
            ms * statistics.median(r["latencies"]) for r in results if "latencies" in r
        ],
        "scene_change": scene,
    }


def latency_summary(latency: dict) -> str:
    """The sentence of the soak report, from the numbers."""
    single, planning = latency["latency_ms"], latency["planning_time_ms"]
    offline = latency["offline_planning_time_ms"]
    concurrent = latency["concurrent_latency_ms"]
    worst = max(concurrent, default=float("nan"))
    new = latency["new_port"]
    return (
        f"1 client: median {single:.2f} ms for planning_time {planning:.2f} ms "
        f"({single - planning:+.2f} ms; an empty request to the node "
        f"{latency['empty_round_trip_ms']:.2f} ms; offline planning {offline:.2f} ms, "
        f"served {planning / offline:.2f}x offline); each with a port the node has not met: "
        f"median {new['latency_ms']:.2f} ms for planning_time {new['planning_time_ms']:.2f} ms "
        f"(offline {new['offline_planning_time_ms']:.2f} ms, served "
        f"{new['planning_time_ms'] / new['offline_planning_time_ms']:.2f}x offline); "
        f"{len(concurrent)} at once: medians "
        + ", ".join(f"{value:.2f}" for value in concurrent)
        + f" ms (worst {worst / single:.1f}x one client)"
        + _scene_change_summary(latency.get("scene_change"))
    )


def _scene_change_summary(scene: dict | None) -> str:
    """The scene changes' clause (soaks before it was measured have none)."""
    if not scene:
        return ""
    return (
        f"; {scene['changes']} scene changes (a sphere added, removed): median "
        f"{scene['change_round_trip_ms']:.2f} ms a change, the plan sent right after each "
        f"answered {scene['next_answer_ms']:.2f} ms after the change's response, "
        f"{scene['planned_in_new_scene']} of {scene['changes']} in the new scene"
    )
