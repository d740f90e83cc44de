"""Publishers for the recorder tests, run as processes of their own:

    python recorder_publishers.py messages     known messages with every field set (make_messages)
    python recorder_publishers.py stream       /joint_states at 100 Hz; position[0] counts
    python recorder_publishers.py simulation   /clock at 10 x real time from 42 s, /joint_states

Each publishes until SIGINT. The tests import make_messages to compare what was recorded.
"""

import contextlib
import sys
import time


def _trajectory(i, header, names):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    points = [
        JointTrajectoryPoint(
            positions=[0.1 * i + j for j in range(7)],
            velocities=[0.01 * k] * 7,
            accelerations=[-0.5] * 7,
            effort=[2.0] * 7,
            time_from_start=Duration(sec=k, nanosec=250_000_000),
        )
        for k in range(3)
    ]
    return JointTrajectory(header=header(i), joint_names=names, points=points)


def sample_joint_state(i, header, names):
    """Joint state number `i` of a recording, every field set."""
    from sensor_msgs.msg import JointState

    return JointState(
        header=header,
        name=names,
        position=[0.01 * i + j for j in range(7)],
        velocity=[0.1 * j for j in range(7)],
        effort=[-float(j) for j in range(7)],
    )


def sample_metrics(planning_time):
    """Planning metrics with every field set."""
    from rcm_msgs.msg import PlanningMetrics

    return PlanningMetrics(
        planning_time=planning_time,
        iterations=12,
        nodes=34,
        path_length=1.5,
        distance_to_goal=0.001,
        max_rcm_error=0.0009,
        waypoints=56,
    )


def _markers(i, header):
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
    from sensor_msgs.msg import CompressedImage
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray, MeshFile, UVCoordinate

    marker = Marker(
        header=header(i),
        ns="rcm",
        id=i,
        type=Marker.LINE_STRIP,
        action=Marker.ADD,
        pose=Pose(
            position=Point(x=0.1 * i, y=0.2, z=0.3),
            orientation=Quaternion(x=0.0, y=0.0, z=0.6, w=0.8),
        ),
        scale=Vector3(x=0.01, y=0.02, z=0.03),
        color=ColorRGBA(r=1.0, g=0.5, b=0.25, a=0.75),
        lifetime=Duration(sec=1, nanosec=5),
        frame_locked=True,
        points=[Point(x=float(k), y=float(i), z=0.5) for k in range(4)],
        colors=[ColorRGBA(r=0.125 * k, g=0.25, b=0.375, a=1.0) for k in range(4)],
        texture_resource="package://iiwa_sim/texture.png",
        texture=CompressedImage(header=header(i), format="png", data=bytes([137, 80, 78, 71, i])),
        uv_coordinates=[UVCoordinate(u=0.25 * k, v=0.5) for k in range(4)],
        text=f"edge {i}",
        mesh_resource="package://iiwa_sim/needle.stl",
        mesh_file=MeshFile(filename="needle.stl", data=bytes([0, 1, 2, i])),
        mesh_use_embedded_materials=True,
    )
    return MarkerArray(markers=[marker])


def make_messages() -> dict:
    """Topic -> the messages published on it, in order."""
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Float64, Header, String

    names = [f"iiwa_joint_{j}" for j in range(1, 8)]

    def header(i):
        return Header(stamp=Time(sec=1000 + i, nanosec=500 + i), frame_id="iiwa_link_0")

    states = [sample_joint_state(i, header(i), names) for i in range(20)]
    metrics = [sample_metrics(0.5 + i) for i in range(2)]
    return {
        "/robot_description": [String(data='<robot name="iiwa7_needle"/>')],
        "/joint_states": states,
        "/rcm_planner/trajectory": [_trajectory(i, header, names) for i in range(3)],
        "/iiwa/joint_trajectory": [_trajectory(i, header, names) for i in range(3)],
        "/rcm_planner/markers": [_markers(i, header) for i in range(5)],
        "/rcm_planner/rcm_error": [Float64(data=1e-4 * i) for i in range(20)],
        "/rcm_test/metrics": metrics,
    }


def _spin(node) -> None:
    import rclpy

    with contextlib.suppress(KeyboardInterrupt):
        rclpy.spin(node)


def publish_messages() -> None:
    """make_messages() once each (the description latched), after every subscriber is there."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile

    rclpy.init()
    node = rclpy.create_node("recorder_test_publisher")
    messages = make_messages()
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    publishers = {
        topic: node.create_publisher(
            type(sequence[0]), topic, latched if topic == "/robot_description" else 100
        )
        for topic, sequence in messages.items()
    }
    publishers["/robot_description"].publish(messages["/robot_description"][0])
    print("latched", flush=True)
    live = {
        topic: publisher
        for topic, publisher in publishers.items()
        if topic != "/robot_description"
    }
    while any(publisher.get_subscription_count() == 0 for publisher in live.values()):
        time.sleep(0.01)
    for i in range(max(map(len, messages.values()))):
        for topic, publisher in live.items():
            if i < len(messages[topic]):
                publisher.publish(messages[topic][i])
        time.sleep(0.005)
    assert all(publisher.wait_for_all_acked(Duration(seconds=10)) for publisher in live.values())
    print("done", flush=True)
    _spin(node)  # the latched message stays available


def publish_stream() -> None:
    """/joint_states at 100 Hz; position[0] counts, header.stamp is the publish time."""
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("recorder_test_stream")
    publisher = node.create_publisher(JointState, "/joint_states", 100)
    count = [0]

    def tick():
        message = JointState(
            name=["iiwa_joint_1"], position=[float(count[0])], velocity=[0.0], effort=[0.0]
        )
        message.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(message)
        count[0] += 1

    node.create_timer(0.01, tick)
    _spin(node)


def publish_simulation() -> None:
    """A simulation at 10 x real time from 42 s: /clock and /joint_states at 100 Hz (wall)."""
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("recorder_test_simulation")
    clock = node.create_publisher(Clock, "/clock", 10)
    states = node.create_publisher(JointState, "/joint_states", 100)
    tick = [0]

    def step():
        tick[0] += 1
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(
            42_000_000_000 + tick[0] * 100_000_000, 1_000_000_000
        )
        clock.publish(message)
        states.publish(
            JointState(
                name=["iiwa_joint_1"], position=[float(tick[0])], velocity=[0.0], effort=[0.0]
            )
        )

    node.create_timer(0.01, step)
    _spin(node)


if __name__ == "__main__":
    {"messages": publish_messages, "stream": publish_stream, "simulation": publish_simulation}[
        sys.argv[1]
    ]()
