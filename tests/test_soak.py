"""The short variant of scripts/soak.py: one planner_node over DDS; 4 clients whose time-limited
requests must be served at the same time and whose answers must be their own, a time limit kept,
and no memory / thread / file-descriptor growth over 200 requests. (`python scripts/soak.py` runs
1000.)"""

import importlib.util
import sys
from pathlib import Path

import pytest

from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
_spec = importlib.util.spec_from_file_location("soak", SCRIPTS / "soak.py")
soak = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(soak)
checks = sys.modules["soak_checks"]


@pytest.fixture
def planner(processes, ros_node):
    process = processes.start("planner_node", [str(executable("rcm_planner", "planner_node"))])
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=60)
    yield process, client
    assert process.poll() is None, "planner_node died:\n" + processes.log(process)


def test_short_soak_overlap_own_answers_time_limit_and_memory(planner, processes):
    process, client = planner
    report = soak.soak(
        process.pid,
        client,
        200,
        clients=4,
        per_client=6,
        warmup=10,
        time_limit=1.0,
        latency_requests=10,
        alive=lambda: process.poll() is None,
    )
    print(soak.summary(report))
    assert not report["failures"], soak.summary(report) + "\n" + processes.log(process)[-3000:]
    assert report["overlap"]["wall"] <= 1.5 and report["concurrent"]["answered"] == 24
    latency = report["latency"]
    assert latency["requests"] == 10 and len(latency["concurrent_latency_ms"]) == 4
    assert latency["planning_time_ms"] > 0 and latency["offline_planning_time_ms"] > 0
    assert latency["new_port"]["planning_time_ms"] > 0  # answered with a port of its own
    scene = latency["scene_change"]  # each plan right after a change's response planned in it
    assert scene["changes"] == 4 and scene["planned_in_new_scene"] == 4
    assert report["time_limit"]["round_trip"] <= report["time_limit"]["allowed"]
    memory = report["memory"]
    assert memory["answered"] == 200 and memory["rss_kb_per_request"] < 16.0
    assert memory["after"]["threads"] <= memory["before"]["threads"] + checks.THREAD_SLACK
    assert memory["after"]["fds"] <= memory["before"]["fds"] + checks.FD_SLACK
