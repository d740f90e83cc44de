"""The checks of scripts/soak.py: requests, clients of their own, and what each check measures."""

from __future__ import annotations

import os
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import rclpy
from rclpy.context import Context

from rcm_msgs.srv import PlanPath
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import load_problem

STRICT = load_problem("seed_strict")
# Threads the node may gain over the measured requests: its MultiThreadedExecutor (6 threads)
# starts pool workers lazily, so one or two can appear late; a leak grows with the requests.
THREAD_SLACK = 2
FD_SLACK = 2  # file descriptors (DDS may open a socket late)
REQUEST_TIMEOUT = 60.0
ROUND_TRIP_SLACK = 0.3  # s beyond 1.1 x time_limit for one request: DDS, the response message
OVERLAP_FACTOR = 1.5  # x time_limit: the wall time for --clients time-limited requests at once
SAME_POINT = 1e-9  # rad: a path's first / last point is its request's start / goal


def sample(pid: int) -> dict:
    """The process's resident memory [kB], thread count and open file descriptors, from /proc."""
    status = Path(f"/proc/{pid}/status").read_text()
    rss = next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:"))
    return {
        "rss_kb": rss,
        "threads": len(os.listdir(f"/proc/{pid}/task")),
        "fds": len(os.listdir(f"/proc/{pid}/fd")),
    }


def make_request(i: int) -> PlanPath.Request:
    """The i-th request of the mix: forwards and backwards between the seed's start and goal; 70 %
    rrt_connect, the rest the seed planners with a small iteration budget (they may find no path:
    NO_SOLUTION is an answer too)."""
    forwards = (i // 2) % 2 == 0
    start, goal = (STRICT.start, STRICT.goal) if forwards else (STRICT.goal, STRICT.start)
    kind = i % 10
    request = PlanPath.Request(start=start.tolist(), goal=goal.tolist(), seed=i + 1)
    if kind < 7:
        request.planner = "rrt_connect"
    else:
        request.planner = ("rrt", "rrt_star", "informed_rrt_star")[kind - 7]
        request.max_iterations = 20
    return request


class ClientContext:
    """An rclpy context, node and planner client of its own (one per concurrent caller)."""

    def __init__(self, name: str):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(
            f"{name}_{os.getpid()}_{time.monotonic_ns()}", context=self.context
        )
        self.client = RcmPlannerClient(node=self.node)

    def close(self) -> None:
        self.client.destroy()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def run_requests(client: RcmPlannerClient, indices, alive=lambda: True) -> dict:
    """Sends the requests one after another; counts answers by error code, and the failures."""
    codes, failures = Counter(), []
    for i in indices:
        request = make_request(i)
        try:
            response = client.call(request, timeout=REQUEST_TIMEOUT)
        except TimeoutError as error:
            failures.append(f"request {i}: {error}")
            if not alive():
                failures.append("planner_node died")
                break
            continue
        codes[response.error_code] += 1
        if response.error_code not in (PlanPath.Response.SUCCESS, PlanPath.Response.NO_SOLUTION):
            failures.append(
                f"request {i} ({request.planner}): code {response.error_code}: {response.message}"
            )
        if request.planner == "rrt_connect" and not response.success:
            failures.append(f"request {i}: rrt_connect failed: {response.message}")
    return {"codes": dict(codes), "failures": failures}


def motion_pairs(client: RcmPlannerClient, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """`count` different (start, goal) pairs on the RCM manifold: configurations along a planned
    seed motion, forwards and backwards."""
    planned = client.call(make_request(0), timeout=REQUEST_TIMEOUT)
    if not planned.success:
        raise RuntimeError(f"no seed motion to take configurations from: {planned.message}")
    points = [np.array(p.positions) for p in planned.trajectory.points]
    along = [points[round(f * (len(points) - 1))] for f in np.linspace(0.0, 1.0, count + 1)]
    pairs = [(along[k], along[-1 - k]) for k in range(count)]
    return [(a, b) if k % 2 == 0 else (b, a) for k, (a, b) in enumerate(pairs)]


def answer_mismatch(response, start: np.ndarray, goal: np.ndarray) -> str:
    """Why a successful answer is not the path of its own request, or ""."""
    points = response.trajectory.points
    if not points:
        return "a successful answer without trajectory points"
    first, last = np.array(points[0].positions), np.array(points[-1].positions)
    if np.abs(first - start).max() > SAME_POINT:
        return f"the path starts {np.abs(first - start).max():.3g} rad off its request's start"
    if np.abs(last - goal).max() > SAME_POINT:
        return f"the path ends {np.abs(last - goal).max():.3g} rad off its request's goal"
    return ""


def run_clients(contexts: list[ClientContext], work) -> tuple[list, float]:
    """work(k, client) in one thread per client, released together; (results, wall time [s] from
    the release until the last one returned). A result is None if work raised."""
    results: list = [None] * len(contexts)
    barrier = threading.Barrier(len(contexts) + 1)

    def caller(k: int) -> None:
        barrier.wait(timeout=30)
        try:
            results[k] = work(k, contexts[k].client)
        except Exception as error:  # noqa: BLE001 (reported as this client's failure)
            results[k] = {"failures": [f"client {k}: {error!r}"]}

    threads = [threading.Thread(target=caller, args=(k,)) for k in range(len(contexts))]
    for thread in threads:
        thread.start()
    barrier.wait(timeout=30)
    started = time.monotonic()
    for thread in threads:
        thread.join()
    return results, time.monotonic() - started


def check_overlap(contexts: list[ClientContext], pairs, limit: float) -> dict:
    """Every client sends one request that plans until its time_limit, all at once."""

    def work(k: int, client: RcmPlannerClient) -> dict:
        start, goal = pairs[k]
        request = PlanPath.Request(
            planner="rrt_star",
            start=start.tolist(),
            goal=goal.tolist(),
            max_iterations=10**6,
            time_limit=limit,
            seed=k + 1,
        )
        response = client.call(request, timeout=limit + REQUEST_TIMEOUT)
        if response.error_code not in (PlanPath.Response.SUCCESS, PlanPath.Response.NO_SOLUTION):
            return {"failures": [f"client {k}: code {response.error_code}: {response.message}"]}
        mismatch = answer_mismatch(response, start, goal) if response.success else ""
        return {"failures": [f"client {k}: {mismatch}"] if mismatch else []}

    results, wall = run_clients(contexts, work)
    allowed = OVERLAP_FACTOR * limit
    failures = [f for r in results for f in r["failures"]]
    if wall > allowed:
        failures.append(
            f"{len(contexts)} requests of time_limit {limit:g} s at once took {wall:.2f} s "
            f"> {allowed:.2f} s: not served at the same time"
        )
    return {
        "failures": failures,
        "clients": len(contexts),
        "wall": wall,
        "allowed": allowed,
        "time_limit": limit,
    }


def check_concurrent_answers(contexts: list[ClientContext], pairs, per_client: int) -> dict:
    """The clients at once, each between its own start and goal: every answer is its own."""

    def work(k: int, client: RcmPlannerClient) -> dict:
        failures = []
        for i in range(per_client):
            start, goal = pairs[k] if i % 2 == 0 else pairs[k][::-1]
            response = client.plan(
                start=start, goal=goal, planner="rrt_connect", seed=i + 1, timeout=REQUEST_TIMEOUT
            )
            reason = answer_mismatch(response, start, goal) if response.success else ""
            reason = reason or ("" if response.success else response.message)
            failures += [f"client {k} request {i}: {reason}"] if reason else []
        return {"failures": failures, "answered": per_client}

    results, wall = run_clients(contexts, work)
    answered = sum(r.get("answered", 0) for r in results)
    return {
        "failures": [f for r in results for f in r["failures"]],
        "answered": answered,
        "wall": wall,
    }


def check_time_limit(client: RcmPlannerClient, limit: float) -> dict:
    """A request that cannot finish before its time_limit (rrt_star optimises until then): the node
    must answer by then, whatever the outcome (a path, or NO_SOLUTION on a busy machine). Judged by
    the round trip a client sees, and by the node's own planning_time."""
    allowed = 1.1 * limit + ROUND_TRIP_SLACK
    request = PlanPath.Request(
        planner="rrt_star",
        start=STRICT.start.tolist(),
        goal=STRICT.goal.tolist(),
        max_iterations=10**6,
        time_limit=limit,
        seed=3,
    )
    sent = time.monotonic()
    response = client.call(request, timeout=limit + REQUEST_TIMEOUT)
    round_trip = time.monotonic() - sent
    planning_time = response.metrics.planning_time
    failures = []
    if response.error_code not in (PlanPath.Response.SUCCESS, PlanPath.Response.NO_SOLUTION):
        failures.append(f"time_limit request: code {response.error_code}: {response.message}")
    if round_trip > allowed:
        failures.append(
            f"time_limit {limit} s: answered after {round_trip:.3f} s > {allowed:.3f} s"
        )
    if not 0.0 < planning_time <= round_trip:
        failures.append(
            f"time_limit request: planning_time {planning_time:.3f} s is not within the round "
            f"trip ({round_trip:.3f} s): {response.message}"
        )
    return {
        "failures": failures,
        "time_limit": limit,
        "allowed": allowed,
        "round_trip": round_trip,
        "planning_time": planning_time,
    }


def check_memory(
    pid: int, client: RcmPlannerClient, requests: int, max_kb_per_request: float, alive, progress
) -> dict:
    """`requests` measured sequential requests: all answered, and the node's resident memory,
    threads and file descriptors do not grow with them."""
    before = sample(pid)
    report = {"requests": requests, "before": before, "codes": Counter(), "failures": []}
    started, peak, chunk = time.monotonic(), before["rss_kb"], max(1, requests // 10)
    for first in range(0, requests, chunk):
        part = run_requests(client, range(10_000 + first, 10_000 + min(first + chunk, requests)))
        report["codes"].update(part["codes"])
        report["failures"] += part["failures"]
        if not alive():
            report["failures"].append("planner_node is not running after the requests")
            return report | {"elapsed": time.monotonic() - started, "after": None}
        now = sample(pid)
        peak = max(peak, now["rss_kb"])
        if progress:
            progress(min(first + chunk, requests), now)
    after = sample(pid)
    answered = sum(report["codes"].values())
    per_request = (after["rss_kb"] - before["rss_kb"]) / requests
    report["failures"] += [f"{answered} of {requests} requests answered"] * (answered != requests)
    if per_request >= max_kb_per_request:
        report["failures"].append(
            f"resident memory grew by {per_request:.2f} kB per request "
            f"(limit {max_kb_per_request:g} kB) over {requests} requests"
        )
    for what, slack in (("threads", THREAD_SLACK), ("fds", FD_SLACK)):
        if after[what] > before[what] + slack:
            report["failures"].append(f"{what} {before[what]} -> {after[what]}")
    return report | {
        "after": after,
        "peak_rss_kb": peak,
        "answered": answered,
        "rss_kb_per_request": per_request,
        "elapsed": time.monotonic() - started,
    }
