"""sim_node as a process for the tests that talk to it over DDS (the Sim class), its trajectory
status messages as dicts, and the joint values the simulator starts at (the seed's start)."""

from pathlib import Path

import mujoco
import numpy as np
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_helpers import spin_until
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from iiwa_needle_description import JOINT_NAMES, mjcf
from rcm_msgs.msg import TrajectoryStatus

ROOT = Path(__file__).resolve().parents[1]
SIM_NODE = ROOT / "ros2_ws/install/iiwa_sim/lib/iiwa_sim/sim_node"
LIMIT = np.radians([170, 120, 170, 120, 170, 120, 175])
Q_SEED = np.array(
    [
        0.455635372213,
        0.477677823071,
        0.385052713752,
        -0.898410313466,
        -0.399524854051,
        1.087419150574,
        -0.715610459984,
    ]
)
NAMES = list(JOINT_NAMES)


def set_time(field, seconds):
    """Fill a builtin_interfaces Time or Duration."""
    field.sec, field.nanosec = divmod(round(seconds * 1e9), 1_000_000_000)


def ros_value(value):
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(repr(float(v)) for v in value) + "]"
    return repr(value)


STATE_NAMES = {
    getattr(TrajectoryStatus, name): name.lower()
    for name in ("IDLE", "EXECUTING", "SUCCEEDED", "PREEMPTED", "REJECTED", "CANCELED", "ABORTED")
}


def status_dict(msg: TrajectoryStatus) -> dict:
    return {
        "state": STATE_NAMES[msg.state],
        "reason": msg.reason,
        "id": msg.goal_id,
        "stamp": msg.stamp.sec + 1e-9 * msg.stamp.nanosec,
    }


class Sim:
    """sim_node as a process, and this test's node talking to it."""

    def __init__(self, processes, node, *arguments, **parameters):
        command = [str(SIM_NODE), "--ros-args", *arguments]
        for name, value in parameters.items():
            command += ["-p", f"{name}:={ros_value(value)}"]
        self.processes, self.node = processes, node
        self.process = processes.start("sim_node", command)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.latched = QoSProfile(
            depth=10,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.states, self.statuses, self.clocks = [], [], []
        # Statuses first: the executor serves ready subscriptions in the order they were made, and
        # at real_time_factor 0 the joint states and clock would always be ready before them.
        node.create_subscription(
            TrajectoryStatus,
            "/iiwa/trajectory_status",
            lambda msg: self.statuses.append(status_dict(msg)),
            self.latched,
        )
        node.create_subscription(JointState, "/joint_states", self.states.append, 1000)
        node.create_subscription(Clock, "/clock", self.clocks.append, 1000)
        self.trajectory_pub = node.create_publisher(JointTrajectory, "/iiwa/joint_trajectory", 10)
        self.command_pub = node.create_publisher(
            Float64MultiArray, "/iiwa/joint_position_command", 10
        )
        self.wait_for(
            lambda: (
                self.states
                and self.trajectory_pub.get_subscription_count()
                and self.command_pub.get_subscription_count()
            ),
            30.0,
            "the first joint state",
        )

    def wait_for(self, condition, timeout, what):
        spin_until(
            self.executor,
            condition,
            timeout,
            what,
            lambda: self.processes.assert_alive(self.process),
        )

    def status(self, goal_id, *states, timeout=20.0):
        self.wait_for(
            lambda: any(s["id"] == goal_id and s["state"] in states for s in self.statuses),
            timeout,
            f"status {states} of goal {goal_id}",
        )
        return next(s for s in self.statuses if s["id"] == goal_id and s["state"] in states)

    def next_id(self):
        return max(s["id"] for s in self.statuses) + 1 if self.statuses else 1

    def send_trajectory(self, times, positions, velocities=None, names=NAMES, stamp=0.0):
        msg = JointTrajectory(joint_names=list(names))
        set_time(msg.header.stamp, stamp)
        for i, (t, q) in enumerate(zip(times, positions)):
            point = JointTrajectoryPoint(positions=[float(x) for x in q])
            set_time(point.time_from_start, t)
            if velocities is not None:
                point.velocities = [float(v) for v in velocities[i]]
            msg.points.append(point)
        self.trajectory_pub.publish(msg)

    def send_command(self, values):
        self.command_pub.publish(Float64MultiArray(data=[float(v) for v in values]))

    def position(self):
        return np.array(self.states[-1].position)


def stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def mujoco_pose(model, data, body: str, q) -> np.ndarray:
    """4x4 pose of a body of the MuJoCo model (built from the same URDF, its own kinematics)."""
    data.qpos[mjcf.joint_addresses(model)] = q
    mujoco.mj_kinematics(model, data)
    pose = np.eye(4)
    pose[:3, :3] = data.body(body).xmat.reshape(3, 3)
    pose[:3, 3] = data.body(body).xpos
    return pose


def pose_errors(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Distance [m] and rotation angle [rad] between two poses."""
    relative = a[:3, :3].T @ b[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0)))
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), angle
