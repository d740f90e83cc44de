"""MuJoCo simulation of the KUKA LBR iiwa 7 R800 with the needle: a joint-position-controlled node.

    ros2 run iiwa_sim sim_node [--ros-args -p problem:=seed_patient -p initial_pose:=home ...]

A physics thread steps the model of iiwa_sim.mjcf (generated from the URDF) at physics_rate, paced to
real_time_factor times wall-clock time; the executor runs the subscriptions in the main thread. Each
joint's position servo (kp, kv: iiwa_sim.mjcf) tracks the current goal's reference, with the reference
velocity fed forward (iiwa_sim.trajectory.Reference).

Publishes
  /joint_states (sensor_msgs/JointState), every 1/publish_rate s of sim time: name iiwa_joint_1..7,
      position [rad], velocity [rad/s], effort [Nm] (servo torque; gravity is compensated apart).
      header.stamp: sim time with publish_clock, else wall-clock time.
  /clock (rosgraph_msgs/Clock), with publish_clock only: sim time, with each joint state.
  /robot_description (std_msgs/String; reliable, transient local, depth 1): the URDF, once.
  /iiwa/trajectory_status (std_msgs/String; reliable, transient local, depth 1): JSON
      {"state": ..., "reason": "...", "stamp": sim time [s], "id": goal number}, state one of
        idle       at start-up (id 0)
        executing  the goal was accepted; reason says what it is and at which sim time it starts
        succeeded  its reference reached the last point and every joint is within 1e-4 rad of it
        preempted  a newer goal replaced it first
        rejected   it was invalid (reason says why): nothing moved, the current goal carries on
      Goals (trajectories and position commands) are numbered 1, 2, ... as they arrive. To wait for
      completion, take the first executing/rejected id above the last id seen before sending, then
      wait for that id's succeeded or preempted; a later executing id also means preempted (depth 1:
      a slow reader may miss a status).

Subscribes
  /iiwa/joint_trajectory (trajectory_msgs/JointTrajectory), as ros2_control's
      joint_trajectory_controller: the joint names in any order, but exactly iiwa_joint_1..7; positions
      within the joint limits; velocities (optional) are fed forward. Starts at header.stamp (sim time
      with publish_clock, else wall-clock time; zero or past = when received; with wall stamps and
      real_time_factor 0 always when received), from the position commanded then if the first point
      is after time 0; holds the last point. Replaces the current goal.
  /iiwa/joint_position_command (std_msgs/Float64MultiArray): 7 positions [rad], iiwa_joint_1..7,
      held from now on (a step: large ones saturate the URDF torque limits). Replaces the current goal.
  Invalid goals of either kind are rejected with a warning and a "rejected" status.

Parameters (read-only; `ros2 param describe` shows each one's default and meaning)
  physics_rate [Hz], publish_rate [Hz] (rounded to whole physics steps),
  initial_pose: a named pose of iiwa_needle_description (config/poses.yaml), e.g. seed_start, home;
  initial_positions [rad]: iiwa_joint_1..7 instead of initial_pose, when given;
  real_time_factor (sim time / wall-clock time; 0 = as fast as possible), publish_clock,
  problem: a problem (by name, iiwa_needle_description/problems, or a YAML path) whose `obstacles`
      (table, patient, ...) are drawn in the model as static shapes without contacts, e.g. the
      planner's problem; "" = none.
"""
from __future__ import annotations

import itertools
import json
import math
import sys
import threading
import time
import traceback
from dataclasses import dataclass

import mujoco
import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from iiwa_needle_description import (JOINT_NAMES, START_POSE, DescriptionError, load_scene, named_pose,
                                     urdf_path)
from iiwa_needle_description import mjcf
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from .trajectory import GoalError, Reference, Trajectory, check_positions, check_trajectory

PARAMETERS = {  # name: (default, description); a type instead of a default: unset unless given
    "physics_rate": (1000.0, "physics steps per second of sim time [Hz]"),
    "publish_rate": (100.0, "joint states (and clock messages) per second of sim time [Hz]"),
    "initial_pose": (START_POSE, "named pose at start-up (iiwa_needle_description config/poses.yaml)"),
    "initial_positions": (Parameter.Type.DOUBLE_ARRAY,
                          "joint positions at start-up, iiwa_joint_1..7 [rad] (instead of initial_pose)"),
    "real_time_factor": (1.0, "sim time per wall-clock time; 0 = as fast as possible"),
    "publish_clock": (False, "publish /clock and stamp joint states with sim time"),
    "problem": ("", "problem (name or YAML path) whose obstacles are drawn as static shapes; empty = none"),
}
GOAL_TOLERANCE = 1e-4  # rad: every joint this close to the last point = succeeded
MAX_LAG = 0.5          # s: the physics catches up after shorter stalls, skips longer ones (suspend)
SPIN_TIMEOUT = 0.1     # s: the longest the executor waits before it checks for a shutdown
FAR_AHEAD = 60.0       # s: a trajectory starting this much later likely has a stamp in another clock
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@dataclass(frozen=True)
class Goal:
    id: int
    target: Trajectory | np.ndarray  # a trajectory, or the positions of a position command
    start: float | None              # sim time [s] to start at; None = when the physics takes it up


def sim_time_msg(seconds: float) -> Time:
    nanoseconds = round(seconds * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class SimNode(Node):

    def __init__(self):
        super().__init__("sim_node")
        for name, (default, description) in PARAMETERS.items():
            self.declare_parameter(name, default,
                                   ParameterDescriptor(description=description, read_only=True))
        value = {name: self._value(name) for name in PARAMETERS}
        physics_rate, publish_rate = value["physics_rate"], value["publish_rate"]
        self._rtf, self._publish_clock = value["real_time_factor"], value["publish_clock"]
        if not (math.isfinite(physics_rate) and physics_rate > 0.0):
            raise ValueError(f"physics_rate must be a positive rate in Hz, not {physics_rate}")
        if not 0.0 < publish_rate <= physics_rate:
            raise ValueError(f"publish_rate must be in (0, physics_rate = {physics_rate}] Hz, "
                             f"not {publish_rate}")
        if not (math.isfinite(self._rtf) and self._rtf >= 0.0):
            raise ValueError(f"real_time_factor must be >= 0 (0 = as fast as possible), not {self._rtf}")
        self._steps_per_publish = max(1, round(physics_rate / publish_rate))
        if not math.isclose(self._steps_per_publish * publish_rate, physics_rate, rel_tol=1e-9):
            self.get_logger().warning(
                f"publish_rate {publish_rate} Hz is not physics_rate / an integer: publishing every "
                f"{self._steps_per_publish} steps ({physics_rate / self._steps_per_publish:.6g} Hz)")

        shapes = self._load_scene(value["problem"])
        urdf = urdf_path()
        spec = mjcf.build_spec(urdf, timestep=1.0 / physics_rate)
        mjcf.add_shapes(spec, shapes)   # world geoms only: joint, actuator and site ids are unchanged
        self._model = model = spec.compile()
        self._data = mujoco.MjData(model)
        joints = [model.joint(name).id for name in JOINT_NAMES]
        self._qpos, self._qvel = model.jnt_qposadr[joints], model.jnt_dofadr[joints]
        self._actuators = np.array([model.actuator(name).id for name in JOINT_NAMES])
        self._lower, self._upper = model.jnt_range[joints].T.copy()
        # ctrl = q_ref + kv / kp * v_ref turns the position actuator's kp (ctrl - q) - kv qdot into
        # kp (q_ref - q) + kv (v_ref - qdot): without it the servo would lag kv / kp * velocity.
        self._feed_forward = (-model.actuator_biasprm[self._actuators, 2]
                              / model.actuator_gainprm[self._actuators, 0])
        q0 = self._initial_positions(value["initial_pose"], value["initial_positions"])
        self._data.qpos[self._qpos] = q0
        self._data.ctrl[self._actuators] = q0
        mujoco.mj_forward(model, self._data)
        # Owned by the physics thread: the reference it tracks, since when, and for which goal.
        self._reference, self._reference_start, self._goal_id = Reference.hold(q0), 0.0, None
        # Shared: goals received but not yet taken up by the physics thread.
        self._lock = threading.Lock()
        self._pending: list[Goal] = []
        self._goal_ids = itertools.count(1)  # only the executor thread draws from it

        self._joint_state_pub = self.create_publisher(JointState, "/joint_states", 10)
        self._clock_pub = self.create_publisher(Clock, "/clock", 10) if self._publish_clock else None
        self._status_pub = self.create_publisher(String, "/iiwa/trajectory_status", LATCHED)
        # Once: the node keeps the publisher, so late subscribers get it too (transient local).
        self.create_publisher(String, "/robot_description", LATCHED).publish(
            String(data=urdf.read_text()))
        self._publish_status("idle", 0, "")
        self.create_subscription(JointTrajectory, "/iiwa/joint_trajectory", self._on_trajectory, 10)
        self.create_subscription(Float64MultiArray, "/iiwa/joint_position_command",
                                 self._on_position_command, 10)

        self.failed = False
        self._stop = threading.Event()
        self._physics = threading.Thread(target=self._run, name="physics")
        self.get_logger().info(
            f"simulating {urdf.name} at {physics_rate:g} Hz, real_time_factor {self._rtf:g}, joint "
            f"states every {self._steps_per_publish} steps, /clock {'on' if self._publish_clock else 'off'}")

    def _value(self, name: str):
        try:
            return self.get_parameter(name).value
        except ParameterUninitializedException:
            return None

    def _initial_positions(self, pose: str, positions) -> np.ndarray:
        if positions is None:
            try:
                positions = named_pose(pose)
            except DescriptionError as error:
                raise ValueError(f"initial_pose: {error}") from None
        return check_positions(positions, self._lower, self._upper, "initial_positions")

    def _load_scene(self, problem: str) -> tuple:
        if not problem:
            return ()
        try:
            shapes = load_scene(problem)
        except (DescriptionError, FileNotFoundError) as error:
            # One line (YAML parser messages span several), naming the parameter; main reports it.
            raise ValueError(f"problem: {' '.join(str(error).split())}") from None
        if shapes:
            self.get_logger().info(f"scene: {', '.join(s.name for s in shapes)} from {problem}")
        else:
            self.get_logger().warning(f"scene: no obstacles in {problem}")
        return shapes

    def start(self) -> None:
        """Start the physics thread."""
        self._physics.start()

    def stop(self) -> None:
        """Stop the physics thread (before the node is destroyed: it publishes)."""
        self._stop.set()
        if self._physics.is_alive():
            self._physics.join()

    # --- executor thread -------------------------------------------------------------------------

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        goal_id = next(self._goal_ids)
        points = msg.points
        try:
            trajectory = check_trajectory(
                msg.joint_names,
                [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in points],
                [p.positions for p in points], [p.velocities for p in points],
                [p.accelerations for p in points], self._lower, self._upper)
        except GoalError as error:
            self._reject(goal_id, "trajectory", error)
            return
        self._submit(Goal(goal_id, trajectory, self._start_time(msg.header.stamp)))

    def _on_position_command(self, msg: Float64MultiArray) -> None:
        goal_id = next(self._goal_ids)
        try:
            q = check_positions(msg.data, self._lower, self._upper, "position command")
        except GoalError as error:
            self._reject(goal_id, "position command", error)
            return
        self._submit(Goal(goal_id, q, None))

    def _reject(self, goal_id: int, what: str, error: GoalError) -> None:
        self.get_logger().warning(f"rejected {what} (goal {goal_id}): {error}")
        self._publish_status("rejected", goal_id, str(error))

    def _submit(self, goal: Goal) -> None:
        with self._lock:
            self._pending.append(goal)

    def _start_time(self, stamp: Time) -> float | None:
        """The sim time a trajectory stamped `stamp` starts at; None = when taken up."""
        requested = stamp.sec + 1e-9 * stamp.nanosec
        if requested == 0.0:
            return None
        if self._publish_clock:
            return requested
        if self._rtf == 0.0:  # no relation between wall-clock and sim time
            return None
        wall_delay = requested - 1e-9 * self.get_clock().now().nanoseconds
        return self._data.time + wall_delay * self._rtf  # a float read: safe across threads

    # --- physics thread --------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            self._simulate()
        except Exception:  # noqa: BLE001: whatever it is, the node must not go on without physics
            if not self.context.ok():
                return  # SIGINT/SIGTERM shut the context down while we published: a normal end
            self.get_logger().fatal(f"physics thread failed:\n{traceback.format_exc()}")
            self.failed = True
            self.context.try_shutdown()

    def _simulate(self) -> None:
        model, data = self._model, self._data
        wall_start = time.monotonic()
        self._publish_state()
        for step in itertools.count(1):
            if self._stop.is_set():
                return
            self._take_goals()
            q_ref, v_ref = self._reference.sample(data.time - self._reference_start)
            data.ctrl[self._actuators] = q_ref + self._feed_forward * v_ref
            mujoco.mj_step(model, data)
            self._check_goal()
            if step % self._steps_per_publish == 0:
                self._publish_state()
            # real_time_factor 0: no sleep; mj_step releases the GIL, so the executor still runs.
            if self._rtf > 0.0:
                ahead = data.time / self._rtf - (time.monotonic() - wall_start)
                if ahead > 0.0:
                    self._stop.wait(ahead)
                elif ahead < -MAX_LAG:
                    # Too slow a machine or a long stall: go on from here rather than race ahead.
                    wall_start -= ahead
                    self.get_logger().warning(
                        f"physics fell {-ahead:.2f} s behind real_time_factor {self._rtf:g} (machine "
                        "busy or too slow); going on from here", throttle_duration_sec=5.0)

    def _take_goals(self) -> None:
        with self._lock:
            goals, self._pending = self._pending, []
        for goal in goals:
            now = self._data.time
            commanded = self._reference.sample(now - self._reference_start)[0]
            if isinstance(goal.target, Trajectory):
                reference = Reference(goal.target, commanded)
                start = now if goal.start is None else max(now, goal.start)
                points = len(goal.target.times)
                what = (f"trajectory of {points} point{'s' * (points != 1)} over "
                        f"{reference.duration:.6g} s from sim time {start:.6f} s")
                self.get_logger().info(f"goal {goal.id}: {what}")
                if start - now > FAR_AHEAD:
                    clock = "sim" if self._publish_clock else "wall-clock"
                    self.get_logger().warning(f"goal {goal.id} starts in {start - now:.3g} s: is its "
                                              f"header.stamp in {clock} time?")
            else:  # may stream at a high rate: no log
                reference, start = Reference.hold(goal.target), now
                what = "position command"
            if self._goal_id is not None:
                self._publish_status("preempted", self._goal_id, f"replaced by goal {goal.id}")
            self._reference, self._reference_start, self._goal_id = reference, start, goal.id
            self._publish_status("executing", goal.id, what)

    def _check_goal(self) -> None:
        if self._goal_id is None or self._data.time - self._reference_start < self._reference.duration:
            return
        error = np.abs(self._data.qpos[self._qpos] - self._reference.final).max()
        if error <= GOAL_TOLERANCE:
            self._publish_status("succeeded", self._goal_id,
                                 f"reached the last point, max joint error {error:.1e} rad")
            self._goal_id = None

    def _publish_state(self) -> None:
        data = self._data
        stamp = sim_time_msg(data.time) if self._publish_clock else self.get_clock().now().to_msg()
        if self._clock_pub is not None:
            self._clock_pub.publish(Clock(clock=stamp))
        msg = JointState(name=list(JOINT_NAMES), position=data.qpos[self._qpos].tolist(),
                         velocity=data.qvel[self._qvel].tolist(),
                         effort=data.actuator_force[self._actuators].tolist())
        msg.header.stamp = stamp
        self._joint_state_pub.publish(msg)

    # --- both threads ----------------------------------------------------------------------------

    def _publish_status(self, state: str, goal_id: int, reason: str) -> None:
        status = {"state": state, "reason": reason, "stamp": round(self._data.time, 9), "id": goal_id}
        self._status_pub.publish(String(data=json.dumps(status)))


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = SimNode()
        node.start()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # Not rclpy.spin(): its endless wait can miss the shutdown that rclpy's signal handler does
        # from another thread, and hang; a wait with a timeout notices it within SPIN_TIMEOUT.
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # SIGINT / SIGTERM, also during start-up: a normal end
    except RuntimeError:
        if rclpy.ok():
            raise
        # The same asynchronous shutdown hit the executor while it built its wait set: a normal end.
    except (ValueError, OSError, ParameterException) as error:
        rclpy.logging.get_logger("sim_node").fatal(f"cannot start: {error}")
        return 1
    finally:
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node is not None and node.failed else 0


if __name__ == "__main__":
    sys.exit(main())
