"""Joint goals of the simulator's servo: validation and the reference it tracks (no ROS imports).

A trajectory's reference is exactly the piecewise-linear interpolation of its positions on
time_from_start, because that is the path the planner certifies; given velocities only feed
forward.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from iiwa_needle_description import JOINT_NAMES


class GoalError(ValueError):
    """Why a trajectory or position command was rejected (the message says what to fix)."""


@dataclass(frozen=True)
class Trajectory:
    """A validated trajectory, columns in JOINT_NAMES order."""

    times: np.ndarray  # (n,) s from the trajectory start, >= 0, strictly increasing
    positions: np.ndarray  # (n, 7) rad, within the joint limits
    velocities: np.ndarray | None  # (n, 7) rad/s feed-forward, or None if not given


def check_positions(
    values: Sequence[float], lower: np.ndarray, upper: np.ndarray, what: str = "positions"
) -> np.ndarray:
    """values as an array of len(lower) finite positions within [lower, upper] rad, or
    GoalError."""
    q = np.asarray(values, dtype=float)
    if q.shape != lower.shape:
        raise GoalError(f"{what}: {q.size} values, expected {lower.size}")
    if not np.all(np.isfinite(q)):
        raise GoalError(f"{what}: not finite ({q.tolist()})")
    outside = np.flatnonzero((q < lower) | (q > upper))
    if outside.size:
        j = outside[0]
        raise GoalError(
            f"{what}: {JOINT_NAMES[j]} = {q[j]:.6g} rad is beyond its limits "
            f"[{lower[j]:.6g}, {upper[j]:.6g}]"
        )
    return q


def joint_order(names: Sequence[str]) -> np.ndarray:
    """For each of JOINT_NAMES, its index in names; names must be exactly those joints, any
    order."""
    names = list(names)
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise GoalError(f"duplicate joint names {duplicates}")
    missing = [n for n in JOINT_NAMES if n not in names]
    unknown = [n for n in names if n not in JOINT_NAMES]
    if missing or unknown:
        raise GoalError(
            f"joint names must be exactly {list(JOINT_NAMES)} in any order: "
            f"missing {missing}, unknown {unknown}"
        )
    return np.array([names.index(n) for n in JOINT_NAMES])


def check_trajectory(
    names: Sequence[str],
    times: Sequence[float],
    positions: Sequence[Sequence[float]],
    velocities: Sequence[Sequence[float]],
    accelerations: Sequence[Sequence[float]],
    lower: np.ndarray,
    upper: np.ndarray,
) -> Trajectory:
    """The Trajectory of a JointTrajectory's content (per point: time_from_start, positions and the
    possibly empty velocities and accelerations, in the order of names), or GoalError.

    Accelerations are not used, but are checked like velocities so that no bad number passes.
    """
    order = joint_order(names)
    if len(times) == 0:
        raise GoalError("no points")
    t = np.asarray(times, dtype=float)
    if not np.all(np.isfinite(t)):
        raise GoalError(f"point {np.flatnonzero(~np.isfinite(t))[0]}: time_from_start not finite")
    if t[0] < 0.0:
        raise GoalError(f"point 0: time_from_start {t[0]:.9g} s is negative")
    steps = np.flatnonzero(np.diff(t) <= 0.0)
    if steps.size:
        i = steps[0] + 1
        raise GoalError(
            f"point {i}: time_from_start {t[i]:.9g} s is not after point {i - 1}'s "
            f"{t[i - 1]:.9g} s (times must increase strictly)"
        )
    q = _field(positions, "positions", order, required=True)
    beyond = np.flatnonzero(((q < lower) | (q > upper)).any(axis=1))
    if beyond.size:  # check_positions words the reason
        check_positions(q[beyond[0]], lower, upper, f"point {beyond[0]}: positions")
    _field(accelerations, "accelerations", order)
    return Trajectory(t, q, _field(velocities, "velocities", order))


def _field(
    rows: Sequence[Sequence[float]], field: str, order: np.ndarray, required: bool = False
) -> np.ndarray | None:
    """One field of every point as an (n, 7) array in JOINT_NAMES order; None if no point has
    it."""
    if not required and all(len(row) == 0 for row in rows):
        return None
    values = []
    for i, row in enumerate(rows):
        row = np.asarray(row, dtype=float)
        if row.shape != order.shape:
            raise GoalError(
                f"point {i}: {field}: {row.size} values, expected {order.size}"
                + ("" if required else " (or none in every point)")
            )
        if not np.all(np.isfinite(row)):
            raise GoalError(f"point {i}: {field}: not finite ({row.tolist()})")
        values.append(row[order])
    return np.array(values)


class Reference:
    """What the servo tracks: positions and feed-forward velocities as functions of the time since
    the goal's start. Before the start it holds `start`; after the last point it holds the last
    point.

    A trajectory whose first point is after time 0 is entered by a straight segment from `start`
    (the position commanded when it was received). The feed-forward velocity is the linear
    interpolation of the given velocities, or each segment's slope where none are given (no
    velocities, or the segment from `start`).
    """

    def __init__(self, trajectory: Trajectory, start: np.ndarray):
        times, positions = trajectory.times, trajectory.positions
        if trajectory.velocities is None:
            slopes = np.diff(positions, axis=0) / np.diff(times)[:, None]
            v0, v1 = slopes, slopes
        else:
            v0, v1 = trajectory.velocities[:-1], trajectory.velocities[1:]
        if times[0] > 0.0:
            slope = (positions[0] - start) / times[0]
            times = np.concatenate([[0.0], times])
            positions = np.vstack([start, positions])
            v0, v1 = np.vstack([slope, v0]), np.vstack([slope, v1])
        self.start = np.array(start, dtype=float)
        self.times, self.positions, self._v0, self._v1 = times, positions, v0, v1

    @classmethod
    def hold(cls, q: np.ndarray) -> Reference:
        """Hold q from time 0 on (a position command)."""
        return cls(Trajectory(np.zeros(1), np.array([q], dtype=float), None), q)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def final(self) -> np.ndarray:
        return self.positions[-1]

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position [rad], feed-forward velocity [rad/s]) at t seconds after the start."""
        if t < 0.0:
            return self.start, np.zeros_like(self.start)
        if t >= self.times[-1]:
            return self.positions[-1], np.zeros_like(self.start)
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        a = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        q = self.positions[i] + a * (self.positions[i + 1] - self.positions[i])
        return q, self._v0[i] + a * (self._v1[i] - self._v0[i])


class Stopping:
    """A reference brought to rest along its own path (a canceled goal): from `at` s after the
    goal's start, the path's time runs ever slower, tau = at + s - s^2 / (2 T) for s <= T, so the
    joint velocities fall linearly to zero within T = max |v(at)| / deceleration; the arm stays on
    the trajectory it was following (which the planner certified) and stops where tau ends, at + T
    / 2."""

    def __init__(self, reference: Reference, at: float, deceleration: float):
        self._reference, self.stopped_at = reference, min(at, reference.duration)
        speed = float(np.abs(reference.sample(self.stopped_at)[1]).max())
        self._braking = max(speed / deceleration, 1e-3)
        self.planned_duration = reference.duration
        self.halted_at = self._path_time(
            self._braking
        )  # s into the trajectory where the arm rests
        self.final = reference.sample(self.halted_at)[0]

    def _path_time(self, since: float) -> float:
        since = min(since, self._braking)
        return self.stopped_at + since - since * since / (2.0 * self._braking)

    @property
    def duration(self) -> float:
        return self.stopped_at + self._braking

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if t < self.stopped_at:
            return self._reference.sample(t)
        since = t - self.stopped_at
        q, v = self._reference.sample(self._path_time(since))
        return q, v * max(0.0, 1.0 - since / self._braking)
