"""The nodes' Fast DDS profile (rcm_node_tools.dds): a service reply waits 2 s, not Fast DDS's
100 ms, for the reply reader of a client that has just found the service (on a loaded machine
the recorder's and the simulator's replies were dropped: "failed to send response (timeout)");
a user's own profile file or another middleware is left alone."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from rcm_node_tools.dds import PROFILE_VARIABLE, SERVICE_PROFILE, use_service_profile

TESTS = Path(__file__).parent
RUN_PROBE = "from rcm_node_tools import run_node; run_node('reply_wait_probe')"
# s: the profile's max_blocking_time is 2 s; without it the reply waited 0.10 s (measured)
LONGER_THAN_THE_DEFAULT = 1.5


@pytest.mark.parametrize(
    "environ, used",
    [
        ({}, True),
        ({"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}, True),
        ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, False),
        ({PROFILE_VARIABLE: "/home/user/my_fastdds.xml"}, False),
    ],
)
def test_the_profile_is_used_unless_another_is_chosen(environ, used):
    before, environ = environ, dict(environ)  # the parameter's own dict stays as it was
    assert use_service_profile(environ) is used
    assert environ == ({**before, PROFILE_VARIABLE: str(SERVICE_PROFILE)} if used else before)


def test_a_node_process_waits_for_the_reply_reader_and_fast_dds_reads_the_profile():
    environ = {k: v for k, v in os.environ.items() if k != PROFILE_VARIABLE}
    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            "from rcm_node_tools import run_node; run_node('reply_wait_probe')",
        ],
        cwd=TESTS,
        env={**environ, "PYTHONPATH": f"{TESTS}{os.pathsep}{environ.get('PYTHONPATH', '')}"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert probe.returncode == 0, probe.stderr
    assert "XMLPARSER" not in probe.stderr, probe.stderr
    waited = float(probe.stdout.split("waited")[1])
    assert waited > LONGER_THAN_THE_DEFAULT, probe.stdout
