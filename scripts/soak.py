#!/usr/bin/env python3
"""Soak and load test of planner_node over DDS: many consecutive plan requests, concurrent clients,
time_limit honouring; the node's resident memory, threads and file descriptors before and after.

    source scripts/env.sh
    python scripts/soak.py                  # 1000 requests (mixed planners), 4 concurrent clients
    python scripts/soak.py --requests 100 --json out/soak.json

Starts its own planner_node (in a DDS domain of its own unless ROS_DOMAIN_ID is set) and stops it
at the end. Prints a summary; exits 1 when a check fails:
  * every request is answered (a failure code is an answer; a timeout or a dead node is not)
  * resident memory grows by less than --max-rss-growth MB (default 20) over the measured requests
  * the thread (/proc/<pid>/task) and file-descriptor (/proc/<pid>/fd) counts do not grow
  * --clients clients calling at once are all answered
  * a request that cannot finish (rrt_star, 10**6 iterations) is answered by its time_limit,
    whatever the outcome: round trip <= 1.1 * time_limit + 0.3 s
Requests are cheap on purpose (rrt_connect mostly, the seed planners with few iterations): this
measures the node, not the planners.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402

from rcm_msgs.srv import PlanPath  # noqa: E402
from rcm_planner.client import RcmPlannerClient  # noqa: E402
from rcm_planner.core import load_problem  # noqa: E402

STRICT = load_problem("seed_strict")
# Threads the node may gain over the measured requests: its MultiThreadedExecutor (6 threads)
# starts pool workers lazily, so one or two can appear late; a leak grows with the number of
# requests.
THREAD_SLACK = 2
FD_SLACK = 2  # file descriptors (DDS may open a socket late)
REQUEST_TIMEOUT = 60.0
# s a time-limited request's answer may take beyond 1.1 x its limit: DDS, the response message.
ROUND_TRIP_SLACK = 0.3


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


class _Context:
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
    codes, failures, longest = Counter(), [], 0.0
    for i in indices:
        try:
            response = client.call(make_request(i), timeout=REQUEST_TIMEOUT)
        except TimeoutError as error:
            failures.append(f"request {i}: {error}")
            if not alive():
                failures.append("planner_node died")
                break
            continue
        codes[response.error_code] += 1
        longest = max(longest, response.metrics.planning_time)
        if response.error_code not in (PlanPath.Response.SUCCESS, PlanPath.Response.NO_SOLUTION):
            failures.append(
                f"request {i} ({make_request(i).planner}): code "
                f"{response.error_code}: {response.message}"
            )
        if make_request(i).planner == "rrt_connect" and not response.success:
            failures.append(f"request {i}: rrt_connect failed: {response.message}")
    return {"codes": dict(codes), "failures": failures, "longest_planning_time": longest}


def run_concurrent(clients: int, per_client: int) -> dict:
    """`clients` callers, each with its own context, all sending at once; every one must be
    answered."""
    contexts = [_Context(f"soak_client_{k}") for k in range(clients)]
    results: list[dict | None] = [None] * clients
    barrier = threading.Barrier(clients)
    try:
        for ctx in contexts:
            if not ctx.client.wait_for_server(timeout=30):
                return {
                    "failures": ["a concurrent client did not see the plan service"],
                    "answered": 0,
                }

        def caller(k: int) -> None:
            barrier.wait(timeout=30)
            results[k] = run_requests(
                contexts[k].client, range(1000 + 100 * k, 1000 + 100 * k + per_client)
            )

        threads = [threading.Thread(target=caller, args=(k,)) for k in range(clients)]
        started = time.monotonic()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        elapsed = time.monotonic() - started
    finally:
        for ctx in contexts:
            ctx.close()
    failures = [f for r in results if r is not None for f in r["failures"]]
    failures += [f"client {k} did not finish" for k, r in enumerate(results) if r is None]
    answered = sum(sum(r["codes"].values()) for r in results if r is not None)
    if answered != clients * per_client:
        failures.append(f"{answered} of {clients * per_client} concurrent requests answered")
    return {"failures": failures, "answered": answered, "elapsed": elapsed}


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
            f"time_limit request: planning_time {planning_time:.3f} s is not within "
            "the round "
            f"trip ({round_trip:.3f} s): {response.message}"
        )
    return {
        "failures": failures,
        "time_limit": limit,
        "planning_time": planning_time,
        "allowed": allowed,
        "round_trip": round_trip,
        "code": response.error_code,
        "message": response.message,
    }


def soak(
    pid: int,
    client: RcmPlannerClient,
    requests: int,
    *,
    clients: int = 4,
    per_client: int = 5,
    warmup: int = 20,
    time_limit: float = 0.5,
    max_rss_growth_mb: float = 20.0,
    alive=lambda: True,
    progress=None,
) -> dict:
    """Warm-up (sequential, concurrent, time_limit), then `requests` measured sequential requests.
    Returns the report; report["failures"] is empty when every check passed."""
    report: dict = {"requests": requests, "failures": []}
    warm = run_requests(client, range(warmup), alive)
    report["failures"] += warm["failures"]
    concurrent = run_concurrent(clients, per_client)
    report["concurrent"] = concurrent
    report["failures"] += concurrent["failures"]
    limit = check_time_limit(client, time_limit)
    report["time_limit"] = limit
    report["failures"] += limit["failures"]

    before = sample(pid)
    started = time.monotonic()
    codes, longest, peak_rss = Counter(), 0.0, before["rss_kb"]
    chunk = max(1, requests // 10)
    for first in range(0, requests, chunk):
        part = run_requests(
            client, range(10_000 + first, 10_000 + min(first + chunk, requests)), alive
        )
        codes.update(part["codes"])
        longest = max(longest, part["longest_planning_time"])
        report["failures"] += part["failures"]
        if not alive():
            break
        now = sample(pid)
        peak_rss = max(peak_rss, now["rss_kb"])
        if progress:
            progress(min(first + chunk, requests), now)
    elapsed = time.monotonic() - started
    after = sample(pid) if alive() else None
    report.update(
        before=before,
        after=after,
        peak_rss_kb=peak_rss,
        codes={int(k): v for k, v in codes.items()},
        answered=sum(codes.values()),
        elapsed=elapsed,
        longest_planning_time=longest,
    )
    if after is None:
        report["failures"].append("planner_node is not running after the requests")
        return report
    if report["answered"] != requests:
        report["failures"].append(f"{report['answered']} of {requests} requests answered")
    growth_mb = (after["rss_kb"] - before["rss_kb"]) / 1024
    report["rss_growth_mb"] = growth_mb
    if growth_mb >= max_rss_growth_mb:
        report["failures"].append(
            f"resident memory grew by {growth_mb:.1f} MB (limit {max_rss_growth_mb:g} MB)"
        )
    if after["threads"] > before["threads"] + THREAD_SLACK:
        report["failures"].append(f"threads {before['threads']} -> {after['threads']}")
    if after["fds"] > before["fds"] + FD_SLACK:
        report["failures"].append(f"file descriptors {before['fds']} -> {after['fds']}")
    final = client.call(make_request(0), timeout=REQUEST_TIMEOUT)
    if not final.success:
        report["failures"].append(f"a valid request after the soak failed: {final.message}")
    return report


def summary(report: dict) -> str:
    names = {
        getattr(PlanPath.Response, n): n
        for n in dir(PlanPath.Response)
        if n.isupper() and isinstance(getattr(PlanPath.Response, n), int)
    }
    before, after = report["before"], report.get("after") or {}
    lines = [
        f"requests      {report['answered']} of {report['requests']} answered in "
        f"{report['elapsed']:.1f} s "
        f"({', '.join(f'{names.get(c, c)} {n}' for c, n in sorted(report['codes'].items()))})",
        f"memory (RSS)  {before['rss_kb'] / 1024:.1f} -> {after.get('rss_kb', 0) / 1024:.1f} MB "
        f"(growth {report.get('rss_growth_mb', float('nan')):+.2f} MB, peak "
        f"{report['peak_rss_kb'] / 1024:.1f} MB)",
        f"threads       {before['threads']} -> {after.get('threads')}",
        f"fds           {before['fds']} -> {after.get('fds')}",
        f"concurrent    {report['concurrent']['answered']} answered "
        f"({report['concurrent'].get('elapsed', float('nan')):.1f} s)",
        f"time_limit    {report['time_limit']['time_limit']:g} s -> answered in "
        f"{report['time_limit']['round_trip']:.3f} s (allowed "
        f"{report['time_limit']['allowed']:.3f} s)",
    ]
    lines += [f"FAILED        {f}" for f in report["failures"][:20]]
    lines.append(
        "PASS" if not report["failures"] else f"FAIL ({len(report['failures'])} failures)"
    )
    return "\n".join(lines)


def _planner_executable() -> Path:
    from rcm_planner.bringup import executable

    return executable("rcm_planner", "planner_node")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--requests", type=int, default=1000, help="measured sequential requests (default 1000)"
    )
    parser.add_argument("--clients", type=int, default=4, help="concurrent clients (default 4)")
    parser.add_argument(
        "--per-client", type=int, default=5, help="requests per concurrent client (default 5)"
    )
    parser.add_argument(
        "--warmup", type=int, default=20, help="requests before the measurement (default 20)"
    )
    parser.add_argument(
        "--time-limit", type=float, default=0.5, help="time_limit of the unfinishable request [s]"
    )
    parser.add_argument("--max-rss-growth", type=float, default=20.0, help="MB (default 20)")
    parser.add_argument("--json", type=Path, help="also write the report here")
    args = parser.parse_args(argv)
    if args.requests < 1 or args.clients < 1 or args.per_client < 1 or args.time_limit <= 0:
        parser.error("--requests, --clients, --per-client and --time-limit must be positive")

    log = Path(tempfile.mkdtemp(prefix="rcm_soak_")) / "planner_node.log"
    print(f"ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}; planner_node log: {log}", flush=True)
    with log.open("w") as output:
        process = subprocess.Popen(
            [str(_planner_executable())],
            stdout=output,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
    ctx = None
    try:
        ctx = _Context("soak")
        deadline = time.monotonic() + 60
        while not ctx.client.wait_for_server(timeout=0.5):
            if process.poll() is not None or time.monotonic() > deadline:
                print(f"planner_node did not start:\n{log.read_text()}", file=sys.stderr)
                return 1
        report = soak(
            process.pid,
            ctx.client,
            args.requests,
            clients=args.clients,
            per_client=args.per_client,
            warmup=args.warmup,
            time_limit=args.time_limit,
            max_rss_growth_mb=args.max_rss_growth,
            alive=lambda: process.poll() is None,
            progress=lambda n, s: print(
                f"  {n:5d} requests: RSS "
                f"{s['rss_kb'] / 1024:.1f} MB, "
                f"{s['threads']} threads, {s['fds']} fds",
                flush=True,
            ),
        )
        print(summary(report))
        if args.json:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(report, indent=2, default=str))
        return 1 if report["failures"] else 0
    finally:
        if ctx is not None:
            ctx.close()
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if process.poll() is not None:
                break
            os.killpg(process.pid, sig)
            try:
                process.wait(5)
            except subprocess.TimeoutExpired:
                continue


if __name__ == "__main__":
    sys.exit(main())
