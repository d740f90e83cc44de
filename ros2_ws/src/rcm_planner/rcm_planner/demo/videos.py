"""The demo's videos: an MP4 per executed motion, rendered from the measured joint states, with the
port's tolerance and safety spheres, the planned tip path, and a caption naming the run, the time
since its request and the live RCM error (while the needle is in the body, for insertion and
retraction)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..core import Problem

# A view of the robot, the torso and the port together.
LOOKAT, DISTANCE, AZIMUTH, ELEVATION = (0.62, 0.45, 0.35), 1.8, -55.0, -20.0


def _caption(label: str, moment: float, speed: int, rcm_error: float) -> str:
    pace = f" (x{speed})" if speed > 1 else ""
    error = "needle outside" if math.isnan(rcm_error) else f"RCM error {rcm_error * 1e3:.3f} mm"
    return f"{label}   t = {moment:5.2f} s{pace}   {error}"


def motion_video(path: Path, run: dict, label: str, problem: Problem, marks=()) -> dict:
    """Writes the video of one run (a DemoSession row: `_times`, `_measured`, `_rcm`,
    `_planned_tips`); returns what it is: file, frames, fps, speed, seconds, size, render time.
    `marks`: more spheres (centre, radius, rgba), e.g. the goal tip."""
    from iiwa_needle_description.video import SIZE, Scene, plan_frames, write_video

    constraint = problem.constraint
    scene = Scene(
        spheres=[
            (constraint.point, constraint.tolerance, (1.0, 0.2, 0.2, 0.7)),
            (constraint.point, constraint.safety_radius, (0.2, 0.6, 1.0, 0.12)),
            *marks,
        ],
        path=np.array(run["_planned_tips"]),
        shapes=tuple(o.shape for o in problem.obstacles),
        lookat=LOOKAT,
        distance=DISTANCE,
        azimuth=AZIMUTH,
        elevation=ELEVATION,
    )
    times, measured = np.array(run["_times"]), np.array(run["_measured"])
    plan = plan_frames(times)
    rcm = np.array(run["_rcm"], dtype=float)
    captions = [
        _caption(label, moment, plan.speed, rcm[index])
        for moment, index in zip(plan.times, plan.indices)
    ]
    started = time.monotonic()
    write_video(path, measured[plan.indices], captions, scene, plan.fps)
    return {
        "file": path.name,
        "frames": len(plan.indices),
        "fps": plan.fps,
        "speed": plan.speed,
        "seconds": plan.duration,
        "motion_seconds": float(times[-1] - times[0]),
        "size": list(SIZE),
        "render_seconds": time.monotonic() - started,
    }
