"""`rcm inspect`: what a bag holds, which frames its /tf and /tf_static carry and whether they
chain from world to the needle tip, and, for a recorded execution, how well the robot kept the RCM
and followed the commanded trajectory."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np

from .reader import BagReader

JOINT_STATES, JOINT_STATE_TYPE = "/joint_states", "sensor_msgs/msg/JointState"
TF_TOPICS, TF_TYPE = ("/tf", "/tf_static"), "tf2_msgs/msg/TFMessage"
ROOT_FRAME, TIP_FRAME = "world", "needle_tip"
# What the simulator executed, each stamped with its start time in the joint states' clock.
TRAJECTORY, TRAJECTORY_TYPE = "/iiwa/active_trajectory", "trajectory_msgs/msg/JointTrajectory"


@dataclass
class Execution:
    """The joint states recorded while trajectories were executing (all of them if the bag has no
    trajectory), their RCM error [m] and, against the trajectories, their tracking error [rad]
    (max and mean over all joints and samples)."""

    trajectories: int
    samples: int
    rcm_max: float
    rcm_mean: float
    tracking_max: float | None = None
    tracking_mean: float | None = None
    worst_joint: str = ""


def _ordered(names, values, joint_names) -> np.ndarray | None:
    """`values` (named by `names`) in the order of `joint_names`; None if one is missing."""
    index = {name: i for i, name in enumerate(names)}
    if len(values) != len(names) or any(name not in index for name in joint_names):
        return None
    return np.array([values[index[name]] for name in joint_names], dtype=float)


def _stamp(header) -> int:
    """ns: integers, as seconds since the epoch in a float lose sub-microsecond steps."""
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _joint_states(reader: BagReader, joint_names) -> tuple[np.ndarray, np.ndarray]:
    """Stamps [ns] and positions of the complete joint states."""
    times, positions = [], []
    for _, _, message in reader.decoded([JOINT_STATES]):
        q = _ordered(message.name, message.position, joint_names)
        if q is not None:
            times.append(_stamp(message.header))
            positions.append(q)
    return np.array(times, dtype=np.int64), np.array(positions).reshape(-1, len(joint_names))


def _trajectories(
    reader: BagReader, joint_names, origin: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per executed trajectory: its point times [s since `origin` ns] (its start stamp plus
    time_from_start, in the joint states' clock) and positions."""
    result = []
    for _, _, message in reader.decoded([TRAJECTORY]):
        started = (_stamp(message.header) - origin) * 1e-9
        points = [
            (
                started + p.time_from_start.sec + p.time_from_start.nanosec * 1e-9,
                _ordered(message.joint_names, p.positions, joint_names),
            )
            for p in message.points
        ]
        if points and all(q is not None for _, q in points):
            result.append((np.array([t for t, _ in points]), np.array([q for _, q in points])))
    return result


def _has(reader: BagReader, topic: str, msgtype: str) -> bool:
    return topic in reader.topics and reader.topics[topic].type == msgtype


def frame_parents(reader: BagReader) -> dict[str, dict[str, str]]:
    """Per transform topic of the bag (/tf, /tf_static): every child frame and its parent."""
    topics = [t for t in TF_TOPICS if _has(reader, t, TF_TYPE)]
    parents: dict[str, dict[str, str]] = {t: {} for t in topics}
    for topic, _, message in reader.decoded(topics):
        for transform in message.transforms:
            parents[topic][transform.child_frame_id] = transform.header.frame_id
    return parents


def frame_chain(parents: dict[str, str], root: str = ROOT_FRAME, frame: str = TIP_FRAME) -> list:
    """The frames from `root` to `frame` following the parents; empty when the chain breaks."""
    chain = [frame]
    while chain[-1] != root and chain[-1] in parents and len(chain) <= len(parents):
        chain.append(parents[chain[-1]])
    return chain[::-1] if chain[-1] == root else []


def _frames_lines(reader: BagReader) -> list[str]:
    per_topic = frame_parents(reader)
    if not per_topic:
        return ["transforms: none (no /tf or /tf_static in this bag)"]
    lines = ["transforms:"]
    for topic, parents in per_topic.items():
        lines.append(f"  {topic}: {len(parents)} frames: {', '.join(parents) or '(no message)'}")
    parents = {child: p for frames in per_topic.values() for child, p in frames.items()}
    chain = frame_chain(parents)
    if chain:
        lines.append(f"  {ROOT_FRAME} -> {TIP_FRAME}: chained ({' > '.join(chain)})")
    else:
        lines.append(
            f"  {ROOT_FRAME} -> {TIP_FRAME}: NOT chained (it stops at {_chain_end(parents)})"
        )
    return lines


def _chain_end(parents: dict[str, str]) -> str:
    """Where following the parents from the tip stops (a frame without parent, or a cycle)."""
    frame, seen = TIP_FRAME, set()
    while frame in parents and frame not in seen:
        seen.add(frame)
        frame = parents[frame]
    return frame


def execution(reader: BagReader, rcm_point: np.ndarray) -> Execution | None:
    """None if the bag has no joint states with all the robot's joints (while executing)."""
    if not _has(reader, JOINT_STATES, JOINT_STATE_TYPE):
        return None
    from ..core import JOINT_NAMES, RobotModel, tool_geometry

    stamps, positions = _joint_states(reader, JOINT_NAMES)
    origin = int(stamps[0]) if len(stamps) else 0
    times = (stamps - origin) * 1e-9
    trajectories = (
        _trajectories(reader, JOINT_NAMES, origin)
        if _has(reader, TRAJECTORY, TRAJECTORY_TYPE)
        else []
    )
    errors = []
    if trajectories:
        # A trajectory runs from its first point until its last, or until the next one arrives.
        inside = np.zeros(len(times), dtype=bool)
        for k, (point_times, reference) in enumerate(trajectories):
            end = (
                point_times[-1]
                if k + 1 == len(trajectories)
                else min(point_times[-1], trajectories[k + 1][0][0])
            )
            window = (times >= point_times[0]) & (times <= end)
            inside |= window
            interpolated = np.column_stack(
                [
                    np.interp(times[window], point_times, reference[:, j])
                    for j in range(len(JOINT_NAMES))
                ]
            )
            errors.append(np.abs(positions[window] - interpolated))
        times, positions = times[inside], positions[inside]
    if not len(times):
        return None
    data = RobotModel().create_data()
    rcm = np.array([tool_geometry(*data.tool(q), rcm_point).rcm_distance for q in positions])
    result = Execution(len(trajectories), len(times), float(rcm.max()), float(rcm.mean()))
    if trajectories:
        errors = np.vstack(errors)
        result.tracking_max, result.tracking_mean = float(errors.max()), float(errors.mean())
        result.worst_joint = JOINT_NAMES[int(np.unravel_index(errors.argmax(), errors.shape)[1])]
    return result


def report(reader: BagReader, problem: str = "seed_strict") -> str:
    """The text of `rcm inspect`; `problem` gives the RCM point and tolerance."""
    size = sum(path.stat().st_size for path in reader.files)
    start = datetime.fromtimestamp(reader.start * 1e-9, UTC).isoformat(timespec="milliseconds")
    lines = [
        f"bag:       {reader.path} ({len(reader.files)} file{'s' * (len(reader.files) > 1)}, "
        f"{size / 1024:.1f} KiB)",
        f"start:     {start}",
        f"duration:  {reader.duration:.3f} s",
        f"messages:  {reader.message_count}",
        "topics:",
    ]
    width = max((len(name) for name in reader.topics), default=0)
    type_width = max((len(topic.type) for topic in reader.topics.values()), default=0)
    for name, topic in sorted(reader.topics.items()):
        latched = any(q.get("durability") == "transient_local" for q in topic.offered_qos_profiles)
        lines.append(
            f"  {name:<{width}}  {topic.type:<{type_width}}  {reader.counts[name]:>7}"
            + ("  latched" if latched else "")
        )
    lines += _frames_lines(reader)
    if not _has(reader, JOINT_STATES, JOINT_STATE_TYPE):
        return "\n".join(lines)
    from ..core import load_problem

    constraint = load_problem(problem).constraint
    executed = execution(reader, constraint.point)
    if executed is None:
        lines.append(f"no complete joint state on {JOINT_STATES} to evaluate")
        return "\n".join(lines)
    if executed.trajectories:
        plural = "y" if executed.trajectories == 1 else "ies"
        lines.append(
            f"execution: {executed.trajectories} trajector{plural} on {TRAJECTORY}, "
            f"{executed.samples} joint states while executing"
        )
    else:
        lines.append(f"joint states: {executed.samples} (no trajectory on {TRAJECTORY})")
    lines.append(
        f"  RCM error ({problem}, tolerance {constraint.tolerance * 1e3:.2f} mm): "
        f"max {executed.rcm_max * 1e3:.3f} mm, mean {executed.rcm_mean * 1e3:.3f} mm"
    )
    if executed.tracking_max is not None:
        lines.append(
            f"  joint tracking: max {executed.tracking_max:.4f} rad "
            f"({executed.worst_joint}), "
            f"mean {executed.tracking_mean:.4f} rad"
        )
    return "\n".join(lines)
