"""A throw-away colcon overlay of the stand-in control_msgs and tf2_msgs
(tests/standin_interfaces), for the tests of the code paths meant for a full ROS 2 install.
Built once per content under out/test-overlays/<hash>/ (a lock keeps parallel test workers from
building it twice), with the venv's colcon and interpreter as scripts/setup.sh builds ros2_ws;
processes that should see the stand-ins get `overlay_environment()` as their environment."""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ROOT / "tests" / "standin_interfaces"
OVERLAYS = ROOT / "out" / "test-overlays"
BUILD_TIMEOUT = 900.0  # s: two interface packages take a minute or two on two cores


def _content_hash() -> str:
    digest = hashlib.sha256(sys.version.encode())
    for path in sorted(p for p in SOURCES.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(SOURCES)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def _colcon_build(where: Path) -> None:
    log = where / "build.log"
    command = [
        sys.executable,
        shutil.which("colcon") or "colcon",
        "--log-base",
        str(where / "log"),
        "build",
        "--base-paths",
        str(SOURCES),
        "--build-base",
        str(where / "build"),
        "--install-base",
        str(where / "install"),
        "--cmake-args",
        f"-DPython3_EXECUTABLE={sys.executable}",
        "-DBUILD_TESTING=OFF",
    ]
    with log.open("w") as output:
        done = subprocess.run(
            command, stdout=output, stderr=subprocess.STDOUT, cwd=where, timeout=BUILD_TIMEOUT
        )
    if done.returncode != 0:
        tail = "\n".join(log.read_text().splitlines()[-40:])
        raise RuntimeError(f"building the stand-in interfaces failed ({log}):\n{tail}")


def build_overlay() -> Path:
    """The overlay's install directory, built first if this content has none yet."""
    where = OVERLAYS / _content_hash()
    where.mkdir(parents=True, exist_ok=True)
    done = where / "install" / ".complete"
    with (OVERLAYS / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(where / "build", ignore_errors=True)
            shutil.rmtree(where / "install", ignore_errors=True)
            _colcon_build(where)
            done.touch()
    return where / "install"


def overlay_environment(install: Path) -> dict[str, str]:
    """This process's environment with the overlay sourced on top (its local_setup.bash)."""
    listed = subprocess.run(
        ["bash", "-c", f'source "{install}/local_setup.bash" && env -0'],
        capture_output=True,
        check=True,
        env=os.environ.copy(),
        timeout=60,
    ).stdout
    pairs = (entry.split("=", 1) for entry in listed.decode().split("\0") if "=" in entry)
    return dict(pairs)
