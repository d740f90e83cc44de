"""The Foxglove live view (live_view, `rcm bringup --foxglove`) seen by a plain WebSocket client
that speaks the Foxglove WebSocket protocol itself: advertised channels, subscriptions, binary
message frames decoded with the schemas the server advertises (protobuf descriptors, ros2msg).
The needle-tip transform it streams must match forward kinematics of the simulator's joint
states."""

import asyncio
import base64
import json
import os
import signal
import socket
import struct
import subprocess
import threading
import time

import mujoco
import numpy as np
import pytest
import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from ros_helpers import Output, spin_until
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import JointState
from sim_helpers import mujoco_pose, pose_errors
from trajectory_msgs.msg import JointTrajectory

from iiwa_needle_description import mjcf, urdf_path
from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import JOINT_NAMES, load_problem

PROTOCOL = "foxglove.sdk.v1"  # the subprotocol foxglove-sdk 0.30 serves (its strings say so)
MESSAGE_DATA = 1  # opcode of a binary server message carrying a channel's message


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class FoxgloveClient:
    """Subscribes to topics by name and decodes what arrives with the advertised schemas."""

    def __init__(self, connection):
        self.connection = connection
        self.channels: dict[str, dict] = {}
        self._decoders: dict[int, tuple[str, object]] = {}  # subscription id: topic, decoder

    async def wait_for_channels(self, topics, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not set(topics) <= set(self.channels):
            message = await asyncio.wait_for(self.connection.recv(), deadline - time.monotonic())
            if isinstance(message, str) and json.loads(message)["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in json.loads(message)["channels"]})

    async def subscribe(self, topics) -> None:
        subscriptions = []
        for number, topic in enumerate(topics, 1):
            channel = self.channels[topic]
            self._decoders[number] = (topic, _decoder(channel))
            subscriptions.append({"id": number, "channelId": channel["id"]})
        await self.connection.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    async def messages(self, timeout: float):
        """(topic, log time [ns], decoded message) as they arrive, for `timeout` s."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                frame = await asyncio.wait_for(self.connection.recv(), left)
            except TimeoutError:
                return
            if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                topic, decode = self._decoders[subscription]
                yield topic, log_time, decode(frame[13:])


def _decoder(channel: dict):
    if channel["encoding"] == "protobuf":
        files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
        pool = descriptor_pool.DescriptorPool()
        for file in files.file:
            pool.Add(file)
        message_class = message_factory.GetMessageClass(
            pool.FindMessageTypeByName(channel["schemaName"])
        )
        return message_class.FromString
    assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg", channel
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(_ros2msg_types(channel["schemaName"], channel["schema"]))
    return lambda data: store.deserialize_cdr(data, channel["schemaName"])


def _ros2msg_types(name: str, text: str) -> dict:
    """The types a ros2msg schema defines: the message, then each `MSG: pkg/Type` part."""
    first, *parts = text.split("\n" + "=" * 80 + "\n")
    types = get_types_from_msg(first, name)
    for part in parts:
        header, _, body = part.partition("\n")
        package, _, type_name = header.removeprefix("MSG: ").partition("/")
        types.update(get_types_from_msg(body, f"{package}/msg/{type_name.split('/')[-1]}"))
    return types


async def connect(port: int, timeout: float = 30.0):
    """Retries until the server accepts (it starts with the node)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return await websockets.connect(
                f"ws://127.0.0.1:{port}", subprotocols=[PROTOCOL], max_size=None
            )
        except OSError:
            assert time.monotonic() < deadline, f"no live view on port {port}"
            await asyncio.sleep(0.2)


def _pose(transform) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    r, t = transform.rotation, transform.translation
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    pose[:3, 3] = [t.x, t.y, t.z]
    return pose


def tip_pose(message) -> tuple[int, np.ndarray]:
    """Stamp [ns] and world -> needle_tip of one FrameTransforms message."""
    edges = {t.child_frame_id: t for t in message.transforms}
    (stamp,) = {t.timestamp.seconds * 1_000_000_000 + t.timestamp.nanos for t in edges.values()}
    pose, frame = np.eye(4), "needle_tip"
    while frame != "world":
        pose, frame = _pose(edges[frame]) @ pose, edges[frame].parent_frame_id
    return stamp, pose


class JointStates:
    """The simulator's joint states by stamp, collected by spinning the test's node in a thread."""

    def __init__(self, node, executor):
        self.by_stamp: dict[int, list[float]] = {}
        self._stop = threading.Event()
        node.create_subscription(JointState, "/joint_states", self._on_state, 100)
        self._thread = threading.Thread(target=self._spin, args=(executor,), daemon=True)
        self._thread.start()

    def _on_state(self, msg) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.by_stamp[stamp] = [msg.position[list(msg.name).index(n)] for n in JOINT_NAMES]

    def _spin(self, executor) -> None:
        while not self._stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


SUCCEEDED = 2  # rcm_msgs/TrajectoryStatus.state


async def _watch(port: int, start_motion, timeout: float = 30.0) -> dict[str, list]:
    """What the live view sends from subscribing until the motion, started once the frames are
    flowing to this client, has succeeded (its trajectory status says so)."""
    connection = await connect(port)
    client = FoxgloveClient(connection)
    topics = ["/tf", "/rcm_planner/markers", "/robot_description", "/iiwa/trajectory_status"]
    await client.wait_for_channels(topics, 20)
    await client.subscribe(topics)
    received = {topic: [] for topic in topics}
    async for topic, _, message in client.messages(timeout):
        received[topic].append(message)
        if topic == "/tf" and len(received["/tf"]) == 1:
            start_motion()
        if topic == "/iiwa/trajectory_status" and message.state == SUCCEEDED:
            break
    await connection.close()
    received["channels"] = client.channels
    return received


def test_live_view_streams_the_robot_frames_markers_and_description(processes, ros_node):
    port = free_port()
    for name, package in (("sim", "iiwa_sim"), ("planner", "rcm_planner")):
        processes.start(name, [str(executable(package, f"{name}_node"))])
    live = processes.start(
        "live",
        [str(executable("rcm_planner", "live_view")), "--ros-args", "-p", f"port:={port}"],
    )
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=30)
    goal = load_problem("seed_strict").goal
    planned = client.plan(goal=goal, planner="rrt_connect", seed=2, timeout=60)
    assert planned.success, planned.message
    # Executed through the simulator's topic while the client watches.
    commands = ros_node.create_publisher(JointTrajectory, "/iiwa/joint_trajectory", 10)
    spin_until(client._executor, lambda: commands.get_subscription_count() > 0, 20, "the sim")
    states = JointStates(ros_node, client._executor)
    trajectory = planned.trajectory
    trajectory.header.stamp.sec = trajectory.header.stamp.nanosec = 0  # start when received
    try:
        received = asyncio.run(_watch(port, lambda: commands.publish(trajectory)))
    finally:
        states.stop()
    assert live.poll() is None, processes.log(live)
    os.killpg(live.pid, signal.SIGINT)
    assert live.wait(20) == 0, processes.log(live)

    channels = received["channels"]
    assert channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
    assert channels["/rcm_planner/markers"]["schemaName"] == "foxglove.SceneUpdate"
    model = mjcf.build_model()
    mj_data = mujoco.MjData(model)
    matched, moved = 0, set()
    for message in received["/tf"]:
        stamp, pose = tip_pose(message)
        if stamp in states.by_stamp:
            q = states.by_stamp[stamp]
            distance, angle = pose_errors(pose, mujoco_pose(model, mj_data, "needle_tip", q))
            assert distance <= 1e-6 and angle <= 1e-6, (distance, angle)
            matched += 1
            moved.add(tuple(np.round(pose[:3, 3], 4)))
    assert matched >= 50 and len(moved) > 10, (matched, len(received["/tf"]), len(moved))

    # The markers, sent on subscription (latched): RCM sphere, port normal, the planned tip path.
    entities = {e.id: e for update in received["/rcm_planner/markers"] for e in update.entities}
    constraint = load_problem("seed_patient").constraint
    (rcm,) = entities["rcm_planner/0"].spheres
    assert rcm.size.x == pytest.approx(2 * constraint.tolerance)
    position = rcm.pose.position
    np.testing.assert_allclose([position.x, position.y, position.z], constraint.point)
    assert entities["rcm_planner/2"].arrows and len(entities["rcm_planner/5"].lines[0].points) > 2
    assert entities["rcm_planner_scene/100"].cubes and entities["rcm_planner_scene/101"].spheres
    assert received["/robot_description"][-1].data == urdf_path().read_text()
    assert received["/iiwa/trajectory_status"][-1].state == SUCCEEDED, processes.log(live)


def test_a_taken_port_is_one_clear_line_and_the_bringup_runs_on(processes, tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        alone = processes.start(
            "alone",
            [str(executable("rcm_planner", "live_view")), "--ros-args", "-p", f"port:={port}"],
        )
        assert alone.wait(30) == 2
        assert f"live view: cannot serve on 127.0.0.1:{port}: " in processes.log(alone)
        assert "Address already in use" in processes.log(alone)

        bringup = subprocess.Popen(
            [str(executable("rcm_planner", "rcm")), "bringup", "--no-recorder", "--foxglove"]
            + ["--port", str(port)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            output = Output(bringup)
            output.wait_for("[bringup] live exited with code 2; the others keep running", 60)
            assert output.wait_for("ready: problem", 60).startswith("[planner] ")
            assert bringup.poll() is None
            os.killpg(bringup.pid, signal.SIGINT)
            assert bringup.wait(30) == 0
        finally:
            if bringup.poll() is None:
                os.killpg(bringup.pid, signal.SIGKILL)
                bringup.wait()


async def _drop_then_close(port: int) -> None:
    """One client that drops its TCP connection (RST, as a killed browser tab), one that closes."""
    dropped = await connect(port)
    await asyncio.sleep(0.3)
    dropped.transport.get_extra_info("socket").setsockopt(
        socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0)
    )
    dropped.transport.abort()
    await asyncio.sleep(0.3)
    closed = await connect(port)
    await closed.close()
    await asyncio.sleep(0.5)


def test_a_client_that_drops_its_connection_is_an_ordinary_disconnect(processes):
    port = free_port()
    live = processes.start(
        "live",
        [str(executable("rcm_planner", "live_view")), "--ros-args", "-p", f"port:={port}"],
    )
    asyncio.run(_drop_then_close(port))
    os.killpg(live.pid, signal.SIGINT)
    assert live.wait(20) == 0, processes.log(live)
    log = processes.log(live)
    assert "[ERROR]" not in log and "[WARN]" not in log, log
    assert all(line.startswith("[INFO]") for line in log.splitlines() if "Error receiving" in line)
    assert log.count("Foxglove client left without closing its connection") == 1, log
    assert log.count("Foxglove: Connection closed by client") == 2, log
