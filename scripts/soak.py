#!/usr/bin/env python3
"""Soak and load test of planner_node over DDS: many consecutive plan requests, overlapping
clients, time_limit honouring; the node's resident memory, threads and file descriptors.

    source scripts/env.sh
    python scripts/soak.py                  # 1000 requests (mixed planners), 4 clients at once
    python scripts/soak.py --requests 200 --json out/soak.json

Starts its own planner_node (in a DDS domain of its own unless ROS_DOMAIN_ID is set) and stops it
at the end. Prints a summary; exits 1 when a check fails:
  * every request is answered (a failure code is an answer; a timeout or a dead node is not)
  * overlap: --clients clients each send a request that runs until its time_limit (rrt_star,
    10**6 iterations) at once; all are answered within 1.5 x time_limit of wall time (a node that
    serves one at a time needs --clients x time_limit), each answer for its own start and goal
  * concurrency: the clients then send --per-client rrt_connect requests each, between their own
    start and goal; every path starts at its request's start and ends at its goal
  * latency (reported, not judged): --latency-requests rrt_connect requests from one client, call
    to response, against the planning_time the node reports and the same requests planned
    offline; then from every client at once (scripts/soak_latency.py)
  * a single time-limited request is answered within 1.1 x time_limit + 0.3 s, whatever the outcome
  * resident memory grows by less than --max-rss-per-request kB per measured request (default
    16; a leaked trajectory is tens of kB), and the thread (/proc/<pid>/task) and
    file-descriptor (/proc/<pid>/fd) counts do not grow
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
import time
from pathlib import Path

os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from soak_checks import (  # noqa: E402
    REQUEST_TIMEOUT,
    ClientContext,
    check_concurrent_answers,
    check_memory,
    check_overlap,
    check_time_limit,
    make_request,
    motion_pairs,
    run_requests,
)
from soak_latency import latency_summary, measure_latency  # noqa: E402

from rcm_msgs.srv import PlanPath  # noqa: E402
from rcm_planner.client import RcmPlannerClient  # noqa: E402


def soak(
    pid: int,
    client: RcmPlannerClient,
    requests: int,
    *,
    clients: int = 4,
    per_client: int = 5,
    warmup: int = 20,
    time_limit: float = 1.0,
    latency_requests: int = 50,
    max_rss_kb_per_request: float = 16.0,
    alive=lambda: True,
    progress=None,
) -> dict:
    """Warm-up, overlapping and concurrent clients, one time-limited request, then `requests`
    measured sequential ones. report["failures"] is empty when every check passed."""
    report: dict = {
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "warmup": run_requests(client, range(warmup), alive),
    }
    pairs = motion_pairs(client, clients)
    contexts = [ClientContext(f"soak_client_{k}") for k in range(clients)]
    try:
        if not all(ctx.client.wait_for_server(timeout=30) for ctx in contexts):
            raise RuntimeError("a concurrent client did not see the plan service")
        report["overlap"] = check_overlap(contexts, pairs, time_limit)
        report["concurrent"] = check_concurrent_answers(contexts, pairs, per_client)
        report["latency"] = measure_latency(client, contexts, pairs, latency_requests)
    finally:
        for ctx in contexts:
            ctx.close()
    report["time_limit"] = check_time_limit(client, time_limit)
    report["memory"] = check_memory(pid, client, requests, max_rss_kb_per_request, alive, progress)
    final = client.call(make_request(0), timeout=REQUEST_TIMEOUT)
    report["final"] = {"failures": [] if final.success else [f"then: {final.message}"]}
    report["failures"] = [
        f for part in report.values() if isinstance(part, dict) for f in part["failures"]
    ]
    return report


def summary(report: dict) -> str:
    memory, overlap = report["memory"], report["overlap"]
    before, after = memory["before"], memory.get("after") or {}
    codes = {
        getattr(PlanPath.Response, n): n
        for n in dir(PlanPath.Response)
        if n.isupper() and isinstance(getattr(PlanPath.Response, n), int)
    }
    answers = ", ".join(f"{codes.get(c, c)} {n}" for c, n in sorted(memory["codes"].items()))
    lines = [
        f"requests      {memory.get('answered', 0)} of {memory['requests']} answered in "
        f"{memory['elapsed']:.1f} s ({answers})",
        f"memory (RSS)  {before['rss_kb'] / 1024:.1f} -> {after.get('rss_kb', 0) / 1024:.1f} MB "
        f"({memory.get('rss_kb_per_request', float('nan')):+.2f} kB per request)",
        f"threads, fds  {before['threads']} -> {after.get('threads')}, "
        f"{before['fds']} -> {after.get('fds')}",
        f"overlap       {overlap['clients']} requests of {overlap['time_limit']:g} s at once "
        f"answered in {overlap['wall']:.2f} s (allowed {overlap['allowed']:.2f} s)",
        f"concurrent    {report['concurrent']['answered']} answered in "
        f"{report['concurrent']['wall']:.2f} s, each for its own start and goal",
        f"latency       {latency_summary(report['latency'])}",
        f"time_limit    {report['time_limit']['time_limit']:g} s -> answered in "
        f"{report['time_limit']['round_trip']:.3f} s (allowed "
        f"{report['time_limit']['allowed']:.3f} s)",
    ]
    lines += [f"FAILED        {f}" for f in report["failures"][:20]]
    lines.append(
        "PASS" if not report["failures"] else f"FAIL ({len(report['failures'])} failures)"
    )
    return "\n".join(lines)


def parse_args(argv) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--requests", type=int, default=1000, help="measured sequential requests (default 1000)"
    )
    parser.add_argument("--clients", type=int, default=4, help="clients at once (default 4)")
    parser.add_argument(
        "--per-client", type=int, default=5, help="requests per concurrent client (default 5)"
    )
    parser.add_argument(
        "--warmup", type=int, default=20, help="requests before the measurement (default 20)"
    )
    parser.add_argument(
        "--time-limit", type=float, default=1.0, help="time_limit of the unfinishable requests [s]"
    )
    parser.add_argument(
        "--max-rss-per-request", type=float, default=16.0, help="kB per request (default 16)"
    )
    parser.add_argument(
        "--latency-requests",
        type=int,
        default=50,
        help="requests per client for the latency figures (default 50)",
    )
    parser.add_argument("--json", type=Path, help="also write the report here")
    args = parser.parse_args(argv)
    if (
        min(args.requests, args.clients, args.per_client, args.latency_requests) < 1
        or args.time_limit <= 0
    ):
        parser.error("--requests, --clients, --per-client and --time-limit must be positive")
    return args


def start_planner(log: Path) -> subprocess.Popen:
    from rcm_planner.bringup import executable

    with log.open("w") as output:
        return subprocess.Popen(
            [str(executable("rcm_planner", "planner_node"))],
            stdout=output,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )


def stop(process: subprocess.Popen) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if process.poll() is not None:
            return
        os.killpg(process.pid, sig)
        try:
            process.wait(5)
        except subprocess.TimeoutExpired:
            continue


def main(argv=None) -> int:
    args = parse_args(argv)
    log = Path(tempfile.mkdtemp(prefix="rcm_soak_")) / "planner_node.log"
    print(f"ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}; planner_node log: {log}", flush=True)
    process, ctx = start_planner(log), None
    try:
        ctx = ClientContext("soak")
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
            latency_requests=args.latency_requests,
            max_rss_kb_per_request=args.max_rss_per_request,
            alive=lambda: process.poll() is None,
            progress=lambda n, s: print(
                f"  {n:5d} requests: RSS {s['rss_kb'] / 1024:.1f} MB, {s['threads']} threads, "
                f"{s['fds']} fds",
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
        stop(process)


if __name__ == "__main__":
    sys.exit(main())
