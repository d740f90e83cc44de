"""Execution through a ros2_control joint_trajectory_controller (JTC):
control_msgs/action/FollowJointTrajectory, sent as MoveIt's simple controller manager sends it,
for planner_node's `controller_interface: follow_joint_trajectory`. It fits
execution.TrajectoryExecutor (goal, feedback, outcome), so the planner's start check, result
wait and RCM watch are the same for every controller. A JTC knows nothing of the RCM: the goal
carries joint-space tolerances (path_tolerance from the settings, goal_tolerance =
start_tolerance so the next plan starts where the arm stopped), and the planner's watch cancels
the goal when the measured RCM error passes the tolerance. Needs control_msgs (a full ROS 2
install; not on PyPI)."""

from __future__ import annotations

from dataclasses import dataclass

from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory

from .execution import ACTION, ExecuteTrajectoryInterface, ExecutionCode, ExecutionOutcome


@dataclass(frozen=True)
class Progress:
    """What the planner's watch reads of a JTC's feedback."""

    time_from_start: float  # s into the trajectory (the desired point's)


def _seconds(duration) -> float:
    return duration.sec + 1e-9 * duration.nanosec


def _duration(seconds: float) -> Duration:
    nanoseconds = round(seconds * 1e9)
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class FollowJointTrajectoryInterface:
    """control_msgs/action/FollowJointTrajectory at `name`; the trajectory's joint names are the
    controller's (planner_node's joint_names)."""

    def __init__(self, name: str, path_tolerance: float, goal_tolerance: float, goal_time: float):
        from control_msgs.action import FollowJointTrajectory

        self.action, self.name = FollowJointTrajectory, name
        self._tolerances = (path_tolerance, goal_tolerance, goal_time)
        result = FollowJointTrajectory.Result
        self._codes = {  # error_code: (our code, its name in control_msgs)
            result.SUCCESSFUL: (ExecutionCode.SUCCESSFUL, "SUCCESSFUL"),
            result.INVALID_GOAL: (ExecutionCode.INVALID_GOAL, "INVALID_GOAL"),
            result.INVALID_JOINTS: (ExecutionCode.INVALID_GOAL, "INVALID_JOINTS"),
            result.OLD_HEADER_TIMESTAMP: (ExecutionCode.INVALID_GOAL, "OLD_HEADER_TIMESTAMP"),
            result.PATH_TOLERANCE_VIOLATED: (ExecutionCode.ABORTED, "PATH_TOLERANCE_VIOLATED"),
            result.GOAL_TOLERANCE_VIOLATED: (ExecutionCode.ABORTED, "GOAL_TOLERANCE_VIOLATED"),
        }

    def goal(self, trajectory: JointTrajectory, rcm_point, constraint):
        """The trajectory and its tolerances (the constraint stays with the planner's watch)."""
        from control_msgs.msg import JointTolerance

        path, end, goal_time = self._tolerances
        names = list(trajectory.joint_names)
        return self.action.Goal(
            trajectory=JointTrajectory(joint_names=names, points=trajectory.points),
            path_tolerance=[JointTolerance(name=n, position=path) for n in names],
            goal_tolerance=[JointTolerance(name=n, position=end) for n in names],
            goal_time_tolerance=_duration(goal_time),
        )

    @staticmethod
    def feedback(message) -> Progress:
        return Progress(_seconds(message.desired.time_from_start))

    def outcome(self, response) -> ExecutionOutcome:
        """By the goal's status first (a canceled goal's error_code may say SUCCESSFUL), then its
        error_code, named as control_msgs names it."""
        result = response.result
        code, name = self._codes.get(result.error_code, (ExecutionCode.ABORTED, "unknown"))
        detail = f"{name} ({result.error_code})"
        detail += f": {result.error_string}" if result.error_string else ""
        if response.status == GoalStatus.STATUS_CANCELED:
            return ExecutionOutcome(ExecutionCode.CANCELED, f"canceled: {detail}")
        if response.status != GoalStatus.STATUS_SUCCEEDED and code == ExecutionCode.SUCCESSFUL:
            code = ExecutionCode.ABORTED  # aborted with a success code: still not executed
        return ExecutionOutcome(code, f"{self.name}: {detail}")


def controller_interface(settings):
    """The interface planner_node's settings name, or ValueError saying what is missing."""
    if settings.controller_interface == "execute_trajectory":
        return ExecuteTrajectoryInterface(settings.controller_action or ACTION)
    try:
        return FollowJointTrajectoryInterface(
            settings.controller_action,
            settings.controller_path_tolerance,
            settings.start_tolerance,
            settings.controller_goal_time_tolerance,
        )
    except ImportError:
        raise ValueError(
            "controller_interface follow_joint_trajectory needs control_msgs "
            "(control_msgs/action/FollowJointTrajectory), which is not installed: source a ROS 2 "
            "install that has it (ros-jazzy-control-msgs)"
        ) from None
