"""The simulated arm without ROS: MuJoCo stepped in a thread of its own, each joint's position
servo tracking the current goal's reference (iiwa_sim.trajectory.Reference), goals taken up between
steps. Every goal passes the supervisor (iiwa_sim.supervision) when it is taken up, or is rejected;
while it runs, the RCM watchdog and the path and goal time tolerances may stop it (ABORTED).

Callbacks run in the physics thread: `on_state(Snapshot)` every `publish_every` steps, and
`on_status(goal_id, GoalState, reason, sim_time)` whenever a goal starts (sim_time: when its
reference starts) or ends.
"""

from __future__ import annotations

import itertools
import threading
import time
import traceback
from dataclasses import dataclass
from enum import IntEnum

import mujoco
import numpy as np

from iiwa_needle_description import JOINT_NAMES, mjcf

from .supervision import Port, Supervisor, Violation, mm, segment_distance
from .trajectory import GoalError, Reference, Stopping, Trajectory

GOAL_TOLERANCE = 1e-4  # rad: every joint this close to the reference's end = the goal is done
MAX_LAG = 0.5  # s: the physics catches up after shorter stalls, skips longer ones (suspend)
FAR_AHEAD = 60.0  # s: a trajectory starting this much later likely has a stamp in another clock


class GoalState(IntEnum):
    """The same numbers as rcm_msgs/msg/TrajectoryStatus."""

    IDLE = 0
    EXECUTING = 1
    SUCCEEDED = 2
    PREEMPTED = 3
    REJECTED = 4
    CANCELED = 5
    ABORTED = 6


@dataclass(frozen=True)
class Goal:
    id: int
    target: Trajectory | np.ndarray  # a trajectory, or the positions of a position command
    start: float | None  # sim time [s] to start at; None = when the physics takes it up
    port: Port | None = None  # the RCM its watchdog keeps; None: no constraint known
    # The goal's own tolerances (FollowJointTrajectory's): rad per joint (0: none given) and s
    # (0: none). They only tighten the supervisor's (goal_tolerances).
    path_tolerance: np.ndarray | None = None
    goal_time_tolerance: float = 0.0


@dataclass(frozen=True)
class Snapshot:
    """The measured state after a physics step."""

    time: float  # sim time [s]
    positions: np.ndarray  # rad, JOINT_NAMES order
    velocities: np.ndarray  # rad/s
    efforts: np.ndarray  # Nm, servo torques (gravity is compensated apart)
    tool_base: np.ndarray  # m, base frame
    tip: np.ndarray  # m, base frame
    commanded: np.ndarray  # rad: the servo's reference position
    goal_id: int | None  # the goal being executed, None when done
    goal_time: float  # s since that goal's reference started
    goal_duration: float  # s, its reference's duration


class Physics:
    """Owns the MuJoCo model and data; thread-safe `submit` and `cancel` of goals."""

    def __init__(
        self,
        model: mujoco.MjModel,
        q0: np.ndarray,
        *,
        publish_every: int,
        real_time_factor: float,
        on_state,
        on_status,
        logger,
        supervisor: Supervisor,
    ):
        self.model, self.data = model, mujoco.MjData(model)
        joints = [model.joint(name).id for name in JOINT_NAMES]
        self._qpos, self._qvel = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
        self._actuators = np.array([model.actuator(name).id for name in JOINT_NAMES])
        self.lower, self.upper = model.jnt_range[joints].T.copy()
        # ctrl = q_ref + kv / kp * v_ref turns the position actuator's kp (ctrl - q) - kv qdot into
        # kp (q_ref - q) + kv (v_ref - qdot): without it the servo would lag kv / kp * velocity.
        self._feed_forward = (
            -model.actuator_biasprm[self._actuators, 2]
            / model.actuator_gainprm[self._actuators, 0]
        )
        self._sites = model.site(mjcf.TOOL_BASE_SITE).id, model.site(mjcf.TIP_SITE).id
        self.data.qpos[self._qpos] = q0
        self.data.ctrl[self._actuators] = q0
        mujoco.mj_forward(model, self.data)
        self.publish_every, self.real_time_factor = publish_every, real_time_factor
        self._on_state, self._on_status, self._log = on_state, on_status, logger
        # Owned by the physics thread: the reference it tracks, since when, and for which goal.
        self._reference, self._reference_start, self._goal_id = Reference.hold(q0), 0.0, None
        self.supervisor = supervisor
        # The current goal's port and the first configuration of its reference that leaves it.
        self._port: Port | None = None
        self._violation: Violation | None = None
        self._tolerances = goal_tolerances(Goal(0, q0, None), supervisor.limits)
        self._lock = threading.Lock()  # goals, cancellations and stops not yet taken up
        self._pending: list[Goal] = []
        self._cancel: dict[int, float] = {}  # goal id -> deceleration [rad/s^2]
        self._halt: str | None = None  # why the current goal, whatever it is, is to stop
        self.failed = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="physics")
        # time.monotonic() [s] that the pacing puts sim time 0 at (moved on after a long stall)
        self.wall_start = time.monotonic()

    @property
    def time(self) -> float:
        return self.data.time  # a float read: safe across threads

    def paced(self, sim_time: float) -> float:
        """The time.monotonic() [s] the pacing puts `sim_time` at (real_time_factor > 0): the
        simulator's wall-clock stamps all come from this one schedule, so trajectory starts and
        joint states line up exactly however late a thread publishes them."""
        return self.wall_start + sim_time / self.real_time_factor

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def submit(self, goal: Goal) -> None:
        with self._lock:
            self._pending.append(goal)

    def cancel(self, goal_id: int, deceleration: float) -> None:
        """Bring goal `goal_id` to rest along its trajectory, if it is still the current one."""
        with self._lock:
            self._cancel[goal_id] = deceleration

    def halt(self, why: str) -> None:
        """Bring whatever goal runs to rest along its trajectory; it ends ABORTED with `why`."""
        with self._lock:
            self._halt = why

    def _run(self) -> None:
        try:
            self._simulate()
        except Exception:  # noqa: BLE001 (whatever it is, the simulator must not go on without physics)
            if self._stop.is_set():
                return  # shutting down: a callback's publisher may be gone already
            self._log.fatal(f"physics thread failed:\n{traceback.format_exc()}")
            self.failed = True
            self._stop.set()

    def _simulate(self) -> None:
        model, data = self.model, self.data
        self.wall_start = time.monotonic()
        self._on_state(self.snapshot())
        for step in itertools.count(1):
            if self._stop.is_set():
                return
            self._take_goals()
            q_ref, v_ref = self._reference.sample(data.time - self._reference_start)
            data.ctrl[self._actuators] = q_ref + self._feed_forward * v_ref
            mujoco.mj_step(model, data)
            self._watch_prediction(data.time - self._reference_start, v_ref)
            self._check_goal()
            if step % self.publish_every == 0:
                # mj_step placed the sites before integrating: place them at the new positions.
                mujoco.mj_kinematics(model, data)
                snapshot = self.snapshot()
                self._watch_measured(snapshot)
                self._on_state(snapshot)
            # real_time_factor 0: no sleep; mj_step releases the GIL, so the executor still runs.
            if self.real_time_factor > 0.0:
                self.wall_start = self._pace(self.wall_start)

    def _pace(self, wall_start: float) -> float:
        ahead = self.data.time / self.real_time_factor - (time.monotonic() - wall_start)
        if ahead > 0.0:
            self._stop.wait(ahead)
        elif ahead < -MAX_LAG:
            # Too slow a machine or a long stall: go on from here rather than race ahead.
            wall_start -= ahead
            self._log.warning(
                f"physics fell {-ahead:.2f} s behind real_time_factor "
                f"{self.real_time_factor:g} "
                "(machine busy or too slow); going on from here",
                throttle_duration_sec=5.0,
            )
        return wall_start

    def snapshot(self) -> Snapshot:
        data = self.data
        since = data.time - self._reference_start
        return Snapshot(
            data.time,
            data.qpos[self._qpos].copy(),
            data.qvel[self._qvel].copy(),
            data.actuator_force[self._actuators].copy(),
            data.site_xpos[self._sites[0]].copy(),
            data.site_xpos[self._sites[1]].copy(),
            self._reference.sample(since)[0].copy(),
            self._goal_id,
            since,
            self._reference.duration,
        )

    def _take_goals(self) -> None:
        with self._lock:
            goals, self._pending = self._pending, []
            cancels, self._cancel = self._cancel, {}
            halt, self._halt = self._halt, None
        for goal in goals:
            self._start_goal(goal)
        if self._goal_id in cancels:
            self._start_stopping(cancels[self._goal_id])
        if halt is not None:
            self._abort(halt)

    def _start_goal(self, goal: Goal) -> None:
        """Take a goal up, after the supervisor admitted it (a refused one changes nothing)."""
        now, measured = self.data.time, self.data.qpos[self._qpos].copy()
        commanded = self._reference.sample(now - self._reference_start)
        violation = None
        try:
            if isinstance(goal.target, Trajectory):
                reference, violation = self.supervisor.admit(
                    goal.target, measured, commanded, goal.port
                )
            else:
                self.supervisor.admit_positions(goal.target, measured, goal.port)
                reference = Reference.hold(goal.target)
        except GoalError as error:
            self._on_status(goal.id, GoalState.REJECTED, str(error), now)
            return
        start = now if goal.start is None else max(now, goal.start)
        trajectory = isinstance(goal.target, Trajectory)
        what = self._describe(goal, reference, start) if trajectory else "position command"
        if self._goal_id is not None:
            self._on_status(self._goal_id, GoalState.PREEMPTED, f"replaced by goal {goal.id}", now)
        self._reference, self._reference_start, self._goal_id = reference, start, goal.id
        self._port, self._violation = goal.port, violation
        self._tolerances = goal_tolerances(goal, self.supervisor.limits)
        self._on_status(goal.id, GoalState.EXECUTING, what, start)

    def _describe(self, goal: Goal, reference: Reference, start: float) -> str:
        """A trajectory goal's start, as logged and as its status says."""
        points = len(goal.target.times)
        what = (
            f"trajectory of {points} point{'s' * (points != 1)} over {reference.duration:.6g} s "
            f"from sim time {start:.6f} s"
        )
        self._log.info(f"goal {goal.id}: {what}")
        if start - self.data.time > FAR_AHEAD:
            self._log.warning(
                f"goal {goal.id} starts in {start - self.data.time:.3g} s: is its header.stamp "
                "in the simulator's clock?"
            )
        return what

    def _start_stopping(self, deceleration: float, why: str = "") -> None:
        elapsed = self.data.time - self._reference_start
        self._reference = Stopping(self._reference, max(0.0, elapsed), deceleration, why)
        self._log.info(
            f"goal {self._goal_id}: {why or 'canceled'} {elapsed:.3f} s in; stopping within "
            f"{self._reference.duration - elapsed:.3f} s along the trajectory"
        )

    def _abort(self, why: str) -> None:
        """Stop the current goal (once) at the supervisor's deceleration; it ends ABORTED."""
        if self._goal_id is not None and not isinstance(self._reference, Stopping):
            self._start_stopping(self.supervisor.limits.deceleration, why)

    def _watch_prediction(self, since: float, v_ref: np.ndarray) -> None:
        """Stop now if a stop begun one step later would end past the first configuration that
        leaves the port."""
        violation = self._violation
        if violation is None or isinstance(self._reference, Stopping):
            return
        speed = float(np.abs(v_ref).max())
        halted = since + self.supervisor.stopping_time(speed) + self.supervisor.guard
        if halted >= violation.time:
            self._abort(
                f"RCM watchdog: at {violation.time:.3f} s the trajectory would take the port "
                f"{mm(violation.error)} from the needle (tolerance {mm(self._port.tolerance)})"
            )

    def _watch_measured(self, snapshot: Snapshot) -> None:
        """The measured needle against its port, and the joints against the reference."""
        if self._goal_id is None or isinstance(self._reference, Stopping):
            return
        port = self._port
        if port is not None:
            error = self.supervisor.watch.excess(snapshot.tool_base, snapshot.tip, port)
            if error is not None:
                self._abort(
                    f"RCM watchdog: measured RCM error {mm(error)} beyond the tolerance "
                    f"{mm(port.tolerance)}"
                )
                return
        off = np.abs(snapshot.positions - snapshot.commanded)
        tolerance = self._tolerances[0]
        beyond = np.flatnonzero((tolerance > 0.0) & (off > tolerance))
        if beyond.size:
            j = int(beyond[np.argmax(off[beyond])])
            self._abort(
                f"path tolerance: {JOINT_NAMES[j]} {off[j]:.4f} rad from the reference "
                f"(path_tolerance {tolerance[j]:g} rad)"
            )

    def _check_goal(self) -> None:
        since = self.data.time - self._reference_start
        if self._goal_id is None or since < self._reference.duration:
            return
        error = np.abs(self.data.qpos[self._qpos] - self._reference.final).max()
        late = since - self._reference.duration > self._tolerances[1]
        if error > GOAL_TOLERANCE and not late:
            return
        self._on_status(self._goal_id, *self._ending(error), self.data.time)
        self._goal_id = None

    def _ending(self, error: float) -> tuple[GoalState, str]:
        reference = self._reference
        if error > GOAL_TOLERANCE:
            return GoalState.ABORTED, (
                f"goal time tolerance: {error:.1e} rad from the last point "
                f"{self._tolerances[1]:g} s after the end"
            )
        if not isinstance(reference, Stopping):
            return GoalState.SUCCEEDED, f"reached the last point, max joint error {error:.1e} rad"
        where = (
            f"stopped {reference.halted_at:.3f} s into the trajectory of "
            f"{reference.planned_duration:.3f} s"
        )
        if not reference.why:
            return GoalState.CANCELED, where
        return GoalState.ABORTED, f"{reference.why}; {where}{self._rcm_error_now()}"

    def _rcm_error_now(self) -> str:
        if self._port is None:
            return ""
        base, tip = self.supervisor.watch.tool(self.data.qpos[self._qpos])
        return f", measured RCM error {mm(segment_distance(self._port.point, base, tip))}"


def goal_tolerances(goal: Goal, limits) -> tuple[np.ndarray, float]:
    """The path tolerance per joint [rad; 0: off] and the goal time tolerance [s] a goal runs
    under: the supervisor's, tightened by the goal's own where it gives one (never loosened)."""
    path = np.full(len(JOINT_NAMES), limits.path_tolerance)
    if goal.path_tolerance is not None:
        given = np.asarray(goal.path_tolerance, dtype=float) > 0.0
        own = np.where(given, goal.path_tolerance, np.inf)
        path = np.where(given & ((path <= 0.0) | (own < path)), own, path)
    late = limits.goal_time_tolerance
    if goal.goal_time_tolerance > 0.0:
        late = min(late, goal.goal_time_tolerance)
    return path, late
