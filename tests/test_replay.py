"""`rcm replay` over DDS: order, timing, rate, offset, topic selection and latching; split and
repaired bags replayed whole; every message delivered before it exits; SIGINT and SIGTERM stop it,
also as a background job."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from bag_helpers import LATCHED, T0, topic
from rclpy.serialization import serialize_message

from rcm_planner.bag import BagReader, BagWriter, qos_profile, repair_bag
from rcm_planner.bringup import executable

RELIABLE = qos_profile("keep_last", 10, "reliable", "volatile", 0, 0, "automatic", 0)

REPLAY = (
    "import argparse, sys; from rcm_planner.bag.cli import add_bag_commands; "
    "p = argparse.ArgumentParser(prog='rcm'); "
    "add_bag_commands(p.add_subparsers(dest='command')); "
    "a = p.parse_args(sys.argv[1:]); sys.exit(a.handler(a))"
)


def start_replay(processes, bag: Path, *options: str):
    """`rcm bag replay BAG OPTIONS`, once this test's node has subscribed (10 s at most)."""
    command = [sys.executable, "-c", REPLAY, "replay", str(bag), *options]
    return processes.start("replay", [*command, "--wait-for-subscribers", "10"])


def timed_bag(path: Path) -> list[int]:
    """/robot_description latched at 0, then /rcm_test/counter at irregular times; their log
    times."""
    from std_msgs.msg import Int32, String

    writer = BagWriter(path)
    writer.add_topic(topic("/robot_description", "std_msgs/msg/String", LATCHED))
    writer.add_topic(
        topic(
            "/rcm_test/counter",
            "std_msgs/msg/Int32",
            RELIABLE,
        )
    )
    writer.write("/robot_description", serialize_message(String(data="<robot/>")), T0)
    times = [
        T0 + 50_000_000 + sum((3 + 11 * (k % 5)) * 1_000_000 for k in range(i)) for i in range(16)
    ]
    for i, log_time in enumerate(times):
        writer.write("/rcm_test/counter", serialize_message(Int32(data=i)), log_time)
    writer.close()
    return times


def receive(ros_node, topics: dict, until, timeout: float = 15.0):
    """Subscribes to `topics` {name: (type, qos)} and spins until `until(received)`; returns
    {name: [(receive time ns, message)]}."""
    import rclpy

    received = {name: [] for name in topics}
    for name, (msgtype, qos) in topics.items():
        ros_node.create_subscription(
            msgtype,
            name,
            lambda m, info, n=name: received[n].append((info["received_timestamp"], m)),
            qos,
        )
    executor = rclpy.executors.SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)
    deadline = time.monotonic() + timeout
    while not until(received) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(ros_node)
    executor.shutdown()
    return received


def interval_errors(received: list, recorded: list[int], rate: float = 1.0) -> list[float]:
    """Per pair of consecutive messages: how far the time between their arrivals is from the
    recorded time between them (scaled) [s]."""
    arrivals = [r for r, _ in received]
    return [
        abs((a1 - a0) - (t1 - t0) / rate) * 1e-9
        for a0, a1, t0, t1 in zip(arrivals[:-1], arrivals[1:], recorded[:-1], recorded[1:])
    ]


# This machine's 2 shared vCPUs now and then stall a process for 50-150 ms (a bare Python loop of
# 20 ms sleeps shows it too): timing is judged by counting the intervals between messages (3 to
# 47 ms in the bag) that are kept within 5 ms; a stall spoils one or two of them, a replay that
# ignores the recorded times nearly all.
PASSES = 8
ON_TIME = 0.75


def test_replay_reproduces_order_timing_and_latching(tmp_path, processes, ros_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Int32, String

    times = timed_bag(tmp_path / "bag")
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    player = start_replay(processes, tmp_path / "bag", "--loop")
    got = receive(
        ros_node,
        {"/rcm_test/counter": (Int32, 100), "/robot_description": (String, latched)},
        lambda r: len(r["/rcm_test/counter"]) >= PASSES * len(times),
    )
    assert player.poll() is None, processes.log(player)
    counter = got["/rcm_test/counter"]
    assert [m.data for _, m in counter[: PASSES * len(times)]] == PASSES * list(range(len(times)))
    errors = [
        error
        for k in range(PASSES)
        for error in interval_errors(counter[k * len(times) : (k + 1) * len(times)], times)
    ]
    on_time = sum(error < 0.005 for error in errors)
    assert on_time >= ON_TIME * len(errors), (
        f"{on_time} of {len(errors)} intervals within 5 ms: "
        f"{sorted(round(e * 1e3, 1) for e in errors)[-10:]} ms"
    )
    assert [m.data for _, m in got["/robot_description"]][:1] == ["<robot/>"]
    # Latched: a subscriber that joins later still gets the description.
    late = receive(
        ros_node,
        {"/robot_description": (String, latched)},
        lambda r: r["/robot_description"],
        10.0,
    )
    assert late["/robot_description"][0][1].data == "<robot/>"


def test_replay_rate_offset_and_topic_selection(tmp_path, processes, ros_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Int32, String

    times = timed_bag(tmp_path / "bag")
    offset = 0.2
    kept = [t for t in times if t >= T0 + offset * 1e9]
    player = start_replay(
        processes,
        tmp_path / "bag",
        *("--rate", "2", "--start-offset", str(offset)),
        *("--topics", "/rcm_test/counter", "/robot_description"),
    )
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = receive(
        ros_node,
        {"/rcm_test/counter": (Int32, 100), "/robot_description": (String, latched)},
        lambda r: len(r["/rcm_test/counter"]) >= len(kept) and r["/robot_description"],
    )
    counter = got["/rcm_test/counter"]
    assert [m.data for _, m in counter] == list(range(len(times) - len(kept), len(times)))
    # At twice the speed: the median interval within 5 ms (at the bag's speed: 12 ms off).
    assert np.median(interval_errors(counter, kept, rate=2.0)) < 0.005
    assert got["/robot_description"][0][1].data == "<robot/>"  # latched, from before the offset
    player.wait(10)
    assert player.returncode == 0 and f"replayed {len(kept) + 1} messages" in processes.log(player)


def counter_bag(path: Path, count: int, **options) -> list[int]:
    """/rcm_test/counter 0, 1, ... every 2 ms; their log times."""
    from std_msgs.msg import Int32

    writer = BagWriter(path, **options)
    writer.add_topic(topic("/rcm_test/counter", "std_msgs/msg/Int32", RELIABLE))
    times = [T0 + 2_000_000 * i for i in range(count)]
    for i, log_time in enumerate(times):
        writer.write("/rcm_test/counter", serialize_message(Int32(data=i)), log_time)
    writer.close()
    return times


def replay_all(processes, ros_node, bag: Path, expected: int) -> list[int]:
    """Replays the bag to this test's node: the counters received, in order."""
    from std_msgs.msg import Int32

    player = start_replay(processes, bag)
    got = receive(
        ros_node,
        {"/rcm_test/counter": (Int32, 1000)},
        lambda r: len(r["/rcm_test/counter"]) >= expected,
    )
    assert player.wait(20) == 0, processes.log(player)
    assert f"replayed {expected} messages" in processes.log(player)
    return [m.data for _, m in got["/rcm_test/counter"]]


def test_a_split_bag_replays_as_one(tmp_path, processes, ros_node):
    counter_bag(tmp_path / "split", 300, max_file_size=3000, chunk_size=512)
    assert len(list((tmp_path / "split").glob("*.mcap"))) > 2
    assert replay_all(processes, ros_node, tmp_path / "split", 300) == list(range(300))


def test_a_repaired_bag_replays_what_it_kept(tmp_path, processes, ros_node):
    """The file a recorder killed in the middle of a chunk leaves: what repair keeps, replayed."""
    counter_bag(tmp_path / "whole", 300, chunk_size=512)
    data = (tmp_path / "whole" / "whole_0.mcap").read_bytes()
    bag = tmp_path / "cut"
    bag.mkdir()
    (bag / "cut_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    repair_bag(bag)
    kept = BagReader(bag).message_count
    assert 50 < kept < 300
    assert replay_all(processes, ros_node, bag, kept) == list(range(kept))


def background_replay(bag: Path) -> tuple[subprocess.Popen, int]:
    """`rcm replay --loop` started as a script's background job (SIGINT ignored, as a shell does
    for `&`): the shell, and the replay's pid."""
    shell = subprocess.Popen(
        [
            "bash",
            "-c",
            f'"$0" replay "{bag}" --loop & echo $!; wait $!',
            executable("rcm_planner", "rcm"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    return shell, int(shell.stdout.readline())


def test_replay_stops_on_sigint_and_sigterm_also_in_the_background(tmp_path):
    counter_bag(tmp_path / "bag", 50)
    for stop in (signal.SIGINT, signal.SIGTERM):
        shell, pid = background_replay(tmp_path / "bag")
        try:
            deadline = time.monotonic() + 30
            output = ""
            while "replaying" not in output:
                assert time.monotonic() < deadline, output
                output += shell.stdout.readline()
            os.kill(pid, stop)
            output += shell.communicate(timeout=20)[0]
            assert shell.returncode == 0, (stop, output)
            assert "replayed" in output and "Traceback" not in output, output
        finally:
            if shell.poll() is None:
                os.killpg(shell.pid, signal.SIGKILL)
