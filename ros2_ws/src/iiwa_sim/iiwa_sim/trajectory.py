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


def joint_order(names: Sequence[str], expected: Sequence[str] = JOINT_NAMES) -> np.ndarray:
    """For each of `expected` (the simulator's names of joints 1..7), its index in names; names
    must be exactly those joints, any order."""
    names = list(names)
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise GoalError(f"duplicate joint names {duplicates}")
    missing = [n for n in expected if n not in names]
    unknown = [n for n in names if n not in expected]
    if missing or unknown:
        raise GoalError(
            f"joint names must be exactly {list(expected)} in any order: "
            f"missing {missing}, unknown {unknown}"
        )
    return np.array([names.index(n) for n in expected])


def check_trajectory(
    names: Sequence[str],
    times: Sequence[float],
    positions: Sequence[Sequence[float]],
    velocities: Sequence[Sequence[float]],
    accelerations: Sequence[Sequence[float]],
    lower: np.ndarray,
    upper: np.ndarray,
    expected: Sequence[str] = JOINT_NAMES,
) -> Trajectory:
    """The Trajectory of a JointTrajectory's content (per point: time_from_start, positions and the
    possibly empty velocities and accelerations, in the order of names), or GoalError. expected:
    the simulator's names of joints 1..7.

    Accelerations are not used, but are checked like velocities so that no bad number passes.
    """
    order = joint_order(names, expected)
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


class Entry:
    """The way into a trajectory whose first point is after time 0: a cubic from the position and
    velocity commanded when it was taken up to the first point (at rest there, or at its given
    velocity) in that time, so that neither position nor velocity steps."""

    def __init__(self, q0, v0, q1, v1, duration: float):
        self.q0, self.v0, self.q1, self.v1 = (np.asarray(v, dtype=float) for v in (q0, v0, q1, v1))
        self.duration = float(duration)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Cubic Hermite interpolation: (position [rad], velocity [rad/s]) at t in [0, T]."""
        T, s = self.duration, t / self.duration
        rise = 3 * s**2 - 2 * s**3  # from q0 to q1; the velocity terms below vanish at both ends
        q = self.q0 + rise * (self.q1 - self.q0)
        q = q + T * ((s**3 - 2 * s**2 + s) * self.v0 + (s**3 - s**2) * self.v1)
        slope = (6 * s - 6 * s**2) / T
        v = slope * (self.q1 - self.q0)
        v = v + (3 * s**2 - 4 * s + 1) * self.v0 + (3 * s**2 - 2 * s) * self.v1
        return q, v

    def peak_velocity(self) -> np.ndarray:
        """Per joint, the largest |velocity| [rad/s] on the way (densely sampled)."""
        return np.max([np.abs(self.sample(t)[1]) for t in np.linspace(0.0, self.duration, 65)], 0)

    def peak_acceleration(self) -> np.ndarray:
        """Per joint, the largest |acceleration| [rad/s^2]: a cubic's is linear in time, so at
        either end."""
        T, delta = self.duration, self.q1 - self.q0
        start = (6 * delta - T * (4 * self.v0 + 2 * self.v1)) / T**2
        end = (-6 * delta + T * (2 * self.v0 + 4 * self.v1)) / T**2
        return np.maximum(np.abs(start), np.abs(end))


class Reference:
    """What the servo tracks: positions and feed-forward velocities as functions of the time since
    the goal's start. Before the start it holds `start`; after the last point it holds the last
    point.

    A trajectory whose first point is after time 0 is entered smoothly (Entry) from `start` and
    `start_velocity` (what was commanded when it was taken up). Between points the position is
    linear; the feed-forward velocity is the linear interpolation of the given velocities, or each
    segment's slope where none are given.
    """

    def __init__(self, trajectory: Trajectory, start: np.ndarray, start_velocity=None):
        times, positions = trajectory.times, trajectory.positions
        if trajectory.velocities is None:
            slopes = np.diff(positions, axis=0) / np.diff(times)[:, None]
            v0, v1 = slopes, slopes
        else:
            v0, v1 = trajectory.velocities[:-1], trajectory.velocities[1:]
        self.start = np.array(start, dtype=float)
        self.entry = None
        if times[0] > 0.0:
            arrive = np.zeros(7) if trajectory.velocities is None else trajectory.velocities[0]
            depart = np.zeros(7) if start_velocity is None else start_velocity
            self.entry = Entry(self.start, depart, positions[0], arrive, times[0])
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
        if t < self.times[0]:
            return self.entry.sample(t)
        i = int(np.searchsorted(self.times, t, side="right")) - 1
        a = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
        q = self.positions[i] + a * (self.positions[i + 1] - self.positions[i])
        return q, self._v0[i] + a * (self._v1[i] - self._v0[i])

    def path_samples(self, spacing: float) -> tuple[np.ndarray, np.ndarray]:
        """(times [s], positions [rad]) along the whole reference, at most `spacing` rad apart on
        every joint (the entry by its peak speed): what a check of the path looks at."""
        times = [np.zeros(1)] if self.entry is None else [self._entry_times(spacing)]
        steps = np.abs(np.diff(self.positions, axis=0)).max(axis=1) if len(self.times) > 1 else []
        for i, step in enumerate(steps):
            count = max(1, int(np.ceil(step / spacing)))
            times.append(np.linspace(self.times[i], self.times[i + 1], count + 1)[1:])
        times = np.concatenate([*times, self.times[-1:]])
        return times, np.array([self.sample(t)[0] for t in times])

    def _entry_times(self, spacing: float) -> np.ndarray:
        travel = float(self.entry.peak_velocity().max()) * self.entry.duration
        return np.linspace(0.0, self.entry.duration, max(1, int(np.ceil(travel / spacing))) + 1)


class Stopping:
    """A reference brought to rest along its own path (a canceled goal): from `at` s after the
    goal's start, the path's time runs ever slower, tau = at + s - s^2 / (2 T) for s <= T, so the
    joint velocities fall linearly to zero within T = max |v(at)| / deceleration; the arm stays on
    the trajectory it was following (which the planner certified) and stops where tau ends, at + T
    / 2."""

    def __init__(self, reference: Reference, at: float, deceleration: float, why: str = ""):
        """why: the reason of a stop the controller decided (an abort); empty for a cancel."""
        self._reference, self.stopped_at, self.why = reference, min(at, reference.duration), why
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
