"""Latency of the plan service as clients see it (call to response, as `ros2 service call` waits),
against the planning_time the node reports and the same requests planned offline; one client,
then several at once. Reported by scripts/soak.py, never asserted: speed is the benchmark's to
judge, on a quiet machine."""

from __future__ import annotations

import statistics
import time

import numpy as np
from rcl_interfaces.srv import ListParameters
from soak_checks import REQUEST_TIMEOUT, ClientContext, run_clients

from rcm_msgs.srv import PlanPath
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import PlanRequest, RcmPlanner


def latency_requests(pairs, count: int) -> list[PlanPath.Request]:
    """`count` rrt_connect requests between the pairs, forwards and backwards."""
    requests = []
    for i in range(count):
        start, goal = pairs[i % len(pairs)] if i % 2 == 0 else pairs[i % len(pairs)][::-1]
        requests.append(
            PlanPath.Request(
                planner="rrt_connect", start=start.tolist(), goal=goal.tolist(), seed=i + 1
            )
        )
    return requests


def timed_calls(client: RcmPlannerClient, requests) -> dict:
    """Each request's latency [s] and the planning_time [s] its answer reports."""
    latencies, planning_times, failures = [], [], []
    for request in requests:
        started = time.perf_counter()
        response = client.call(request, timeout=REQUEST_TIMEOUT)
        latencies.append(time.perf_counter() - started)
        planning_times.append(response.metrics.planning_time)
        failures += [] if response.success else [f"latency request: {response.message}"]
    return {"latencies": latencies, "planning_times": planning_times, "failures": failures}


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


def offline_planning_times(requests) -> list[float]:
    """The same requests planned in this process (the node's default settings)."""
    planner = RcmPlanner()
    times = []
    for request in requests:
        result = planner.plan(
            PlanRequest(
                planner=request.planner,
                start=np.array(request.start),
                goal=np.array(request.goal),
                seed=request.seed,
            )
        )
        times.append(result.metrics.planning_time)
    return times


def measure_latency(client, contexts: list[ClientContext], pairs, count: int) -> dict:
    """One client's `count` requests (after as many to warm up), then every context's `count`
    at once; medians in ms."""
    requests = latency_requests(pairs, count)
    timed_calls(client, requests)  # warm-up: the first requests of a client pay for discovery
    single = timed_calls(client, requests)
    empty = empty_round_trips(client, count)
    results, _ = run_clients(contexts, lambda k, each: timed_calls(each, requests))
    failures = single["failures"] + [f for r in results for f in r["failures"]]
    ms = 1e3
    return {
        "failures": failures,
        "requests": count,
        "latency_ms": ms * statistics.median(single["latencies"]),
        "planning_time_ms": ms * statistics.median(single["planning_times"]),
        "offline_planning_time_ms": ms * statistics.median(offline_planning_times(requests)),
        "empty_round_trip_ms": ms * statistics.median(empty) if empty else float("nan"),
        "concurrent_latency_ms": [
            ms * statistics.median(r["latencies"]) for r in results if "latencies" in r
        ],
    }


def latency_summary(latency: dict) -> str:
    """The sentence of the soak report, from the numbers."""
    single, planning = latency["latency_ms"], latency["planning_time_ms"]
    offline = latency["offline_planning_time_ms"]
    concurrent = latency["concurrent_latency_ms"]
    worst = max(concurrent, default=float("nan"))
    return (
        f"1 client: median {single:.2f} ms for planning_time {planning:.2f} ms "
        f"({single - planning:+.2f} ms; an empty request to the node "
        f"{latency['empty_round_trip_ms']:.2f} ms; offline planning {offline:.2f} ms, "
        f"{100 * (planning / offline - 1):+.0f} %); {len(concurrent)} at once: medians "
        + ", ".join(f"{value:.2f}" for value in concurrent)
        + f" ms (worst {worst / single:.1f}x one client)"
    )
