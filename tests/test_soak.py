"""The short variant of scripts/soak.py: one planner_node, many requests over DDS, 4 clients at
once, time_limit honoured; no crash, no memory / thread / file-descriptor growth. (`python
scripts/soak.py` runs the full 1000 requests.)"""

import importlib.util
from pathlib import Path

import pytest

from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("soak", ROOT / "scripts/soak.py")
soak = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(soak)


@pytest.fixture
def planner(processes, ros_node):
    process = processes.start("planner_node", [str(executable("rcm_planner", "planner_node"))])
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=60)
    yield process, client
    assert process.poll() is None, "planner_node died:\n" + processes.log(process)


def test_short_soak_concurrency_and_time_limit(planner, processes):
    process, client = planner
    report = soak.soak(
        process.pid,
        client,
        60,
        clients=4,
        per_client=4,
        warmup=10,
        time_limit=0.5,
        alive=lambda: process.poll() is None,
    )
    print(soak.summary(report))
    assert not report["failures"], soak.summary(report) + "\n" + processes.log(process)[-3000:]
    assert report["answered"] == 60 and report["concurrent"]["answered"] == 16
    # time_limit: the round trip a client sees, whatever the outcome
    assert report["time_limit"]["round_trip"] <= report["time_limit"]["allowed"]
    assert report["after"]["threads"] <= report["before"]["threads"] + soak.THREAD_SLACK
    assert report["after"]["fds"] <= report["before"]["fds"] + soak.FD_SLACK
    assert report["rss_growth_mb"] < 20
