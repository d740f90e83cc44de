"""Bag writing, reading, repair and inspection (rcm_planner.bag), checked with independent
readers: rosbags (rosbag2 reader, its own CDR and .msg parsers) and the mcap library."""

import argparse
import io
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Chunk, DataEnd, Message, MessageIndex
from mcap.stream_reader import StreamReader, get_chunk_data_stream
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from rcm_planner.bag import (
    BagError,
    BagReader,
    BagWriter,
    Topic,
    message_definition,
    qos_profile,
    repair_bag,
    type_hash,
)
from rcm_planner.bag.cli import add_bag_commands
from rcm_planner.bag.definitions import DefinitionError

SHARE = Path(os.environ["VIRTUAL_ENV"]) / "share"
FOREVER = 9223372036854775807  # rmw's infinite duration, ns
LATCHED = qos_profile(
    "keep_last", 1, "reliable", "transient_local", FOREVER, FOREVER, "automatic", FOREVER
)
VOLATILE = qos_profile(
    "keep_last", 10, "best_effort", "volatile", FOREVER, FOREVER, "automatic", FOREVER
)
T0 = 1_700_000_000_000_000_000  # ns


def validate_mcap(path: Path):
    """Everything rosbag2 and Foxglove rely on, checked with the mcap library alone: header
    profile, summary with statistics that match the data, summary CRC, chunk and data-section
    CRCs, message indexes that point at the right messages. Returns the summary."""
    data = path.read_bytes()
    with open(path, "rb") as stream:
        reader = SeekingReader(stream, validate_crcs=True)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        ordered = [m.log_time for _, _, m in reader.iter_messages(log_time_order=True)]
    assert summary is not None and summary.statistics is not None
    footer = len(data) - 8 - (1 + 8 + 20)
    summary_start, summary_offset_start, summary_crc = struct.unpack_from("<QQI", data, footer + 9)
    assert summary_start and summary_offset_start
    assert zlib.crc32(data[summary_start : footer + 1 + 8 + 16]) == summary_crc
    with open(path, "rb") as stream:  # chunk CRCs and the data section CRC in DataEnd
        records = list(StreamReader(stream, validate_crcs=True).records)
    assert any(isinstance(r, DataEnd) and r.data_section_crc for r in records)
    messages = [r for r in records if isinstance(r, Message)]
    stats = summary.statistics
    assert stats.message_count == len(messages) == len(ordered) and ordered == sorted(ordered)
    assert stats.chunk_count == len(summary.chunk_indexes) and (stats.chunk_count or not messages)
    if messages:
        assert (stats.message_start_time, stats.message_end_time) == (min(ordered), max(ordered))
    for channel_id, count in stats.channel_message_counts.items():
        assert count == sum(m.channel_id == channel_id for m in messages)
    indexed = 0
    for index in summary.chunk_indexes:
        chunk_stream = ReadDataStream(io.BytesIO(data[index.chunk_start_offset + 9 :]))
        chunk_bytes = get_chunk_data_stream(Chunk.read(chunk_stream), validate_crc=True)[0].read(
            index.uncompressed_size
        )
        assert index.message_index_offsets, "a chunk without message indexes"
        for channel_id, offset in index.message_index_offsets.items():
            entry = MessageIndex.read(ReadDataStream(io.BytesIO(data[offset + 9 :])))
            assert entry.channel_id == channel_id
            for log_time, at in entry.records:
                (opcode,) = struct.unpack_from("<B", chunk_bytes, at)
                channel, _, stamp = struct.unpack_from("<HIQ", chunk_bytes, at + 9)
                assert (opcode, channel, stamp) == (0x05, channel_id, log_time)
                assert index.message_start_time <= log_time <= index.message_end_time
                indexed += 1
    assert indexed == stats.message_count
    return summary


def topic(name: str, msgtype: str, qos=VOLATILE) -> Topic:
    return Topic(name, msgtype, message_definition(msgtype), type_hash(msgtype), [qos])


def rcm(argv: list[str]) -> int:
    """The bag subcommands under a local `rcm` parser, as cli.py wires them."""
    parser = argparse.ArgumentParser(prog="rcm")
    add_bag_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.handler(args)


def sample_messages():
    """(topic, log time, message) of a small mixed recording, every field set."""
    from builtin_interfaces.msg import Duration, Time
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header, String
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from rcm_msgs.msg import PlanningMetrics

    names = [f"iiwa_joint_{i}" for i in range(1, 8)]
    result = [("/robot_description", T0, String(data='<robot name="iiwa7"/>'))]
    for i in range(40):
        header = Header(stamp=Time(sec=100 + i, nanosec=7 * i), frame_id="iiwa_link_0")
        result.append(
            (
                "/joint_states",
                T0 + 10_000_000 * (i + 1),
                JointState(
                    header=header,
                    name=names,
                    position=[0.01 * i + j for j in range(7)],
                    velocity=[0.1 * j for j in range(7)],
                    effort=[-1.0 * j for j in range(7)],
                ),
            )
        )
    point = JointTrajectoryPoint(
        positions=[0.1] * 7,
        velocities=[0.2] * 7,
        accelerations=[0.3] * 7,
        effort=[0.4] * 7,
        time_from_start=Duration(sec=1, nanosec=5),
    )
    result.append(
        (
            "/iiwa/joint_trajectory",
            T0 + 55_000_000,
            JointTrajectory(
                header=Header(stamp=Time(sec=3, nanosec=4), frame_id="world"),
                joint_names=names,
                points=[point],
            ),
        )
    )
    result.append(
        (
            "/rcm_planner/metrics",
            T0 + 60_000_000,
            PlanningMetrics(
                planning_time=0.5,
                iterations=12,
                nodes=34,
                path_length=1.5,
                distance_to_goal=0.001,
                max_rcm_error=0.0009,
                waypoints=56,
            ),
        )
    )
    return result


TYPES = {
    "/robot_description": "std_msgs/msg/String",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/iiwa/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/rcm_planner/metrics": "rcm_msgs/msg/PlanningMetrics",
}


def write_sample(path: Path, **options) -> list:
    """Writes sample_messages(); returns them as (topic, log time, message, CDR)."""
    # Serialized once: CDR padding bytes are not zeroed, so a second serialization may differ.
    messages = [
        (name, t, message, serialize_message(message))
        for name, t, message in sorted(sample_messages(), key=lambda m: m[1])
    ]  # as received
    writer = BagWriter(path, **options)
    for name, msgtype in TYPES.items():
        writer.add_topic(
            topic(name, msgtype, LATCHED if name == "/robot_description" else VOLATILE)
        )
    for name, log_time, _, data in messages:
        writer.write(name, data, log_time, log_time - 1000)
    writer.close()
    return messages


def test_definitions_are_rosbag2s_and_hashes_the_generated_ones():
    def msg(package, name):
        return (SHARE / package / "msg" / f"{name}.msg").read_text()

    line = "\n" + "=" * 80 + "\n"
    assert message_definition("sensor_msgs/msg/JointState") == (
        msg("sensor_msgs", "JointState")
        + line
        + "MSG: std_msgs/Header\n"
        + msg("std_msgs", "Header")
        + line
        + "MSG: builtin_interfaces/Time\n"
        + msg("builtin_interfaces", "Time")
    )
    rcm_constraint = message_definition("rcm_msgs/msg/RcmConstraint")
    assert [row for row in rcm_constraint.splitlines() if row.startswith("MSG: ")] == [
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Vector3",
    ]
    store = get_typestore(Stores.ROS2_JAZZY)  # computes RIHS01 itself
    for msgtype in (
        "sensor_msgs/msg/JointState",
        "visualization_msgs/msg/MarkerArray",
        "trajectory_msgs/msg/JointTrajectory",
        "std_msgs/msg/String",
    ):
        assert type_hash(msgtype) == store.hash_rihs01(msgtype)
    for bad in ("nope_msgs/msg/Nothing", "std_msgs/msg/Nothing", "not a type"):
        with pytest.raises(DefinitionError):
            message_definition(bad)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_bag_reads_back_with_rosbags_and_validates(tmp_path, compression):
    bag = tmp_path / "sample"
    messages = write_sample(bag, compression=compression, chunk_size=2048)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "sample_0.mcap"]
    summary = validate_mcap(bag / "sample_0.mcap")
    assert len(summary.chunk_indexes) > 1 and {c.compression for c in summary.chunk_indexes} == {
        compression
    }
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == set(TYPES.values()) and {s.encoding for s in schemas.values()} == {
        "ros2msg"
    }
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"] == type_hash(TYPES[channel.topic])
        assert isinstance(yaml.safe_load(channel.metadata["offered_qos_profiles"]), list)

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == [
        "version",
        "storage_identifier",
        "duration",
        "starting_time",
        "message_count",
        "topics_with_message_count",
        "compression_format",
        "compression_mode",
        "relative_file_paths",
        "files",
        "custom_data",
        "ros_distro",
    ]
    assert (info["version"], info["storage_identifier"], info["ros_distro"]) == (
        9,
        "mcap",
        "jazzy",
    )
    assert info["starting_time"]["nanoseconds_since_epoch"] == T0
    assert info["duration"]["nanoseconds"] == max(m[1] for m in messages) - T0
    assert info["message_count"] == len(messages) and info["relative_file_paths"] == [
        "sample_0.mcap"
    ]
    latched = next(
        t
        for t in info["topics_with_message_count"]
        if t["topic_metadata"]["name"] == "/robot_description"
    )
    assert latched["topic_metadata"]["offered_qos_profiles"] == [LATCHED]
    assert latched["topic_metadata"]["serialization_format"] == "cdr"
    assert LATCHED["durability"] == "transient_local" and LATCHED["deadline"] == {
        "sec": 9223372036,
        "nsec": 854775807,
    }

    with AnyReader([bag]) as reader:  # registers the rcm_msgs type from the bag's own definition
        assert {c.topic: (c.msgtype, c.msgcount) for c in reader.connections} == {
            name: (msgtype, sum(m[0] == name for m in messages)) for name, msgtype in TYPES.items()
        }
        qos = next(
            c for c in reader.connections if c.topic == "/robot_description"
        ).ext.offered_qos_profiles
        assert qos[0].durability.name == "TRANSIENT_LOCAL" and qos[0].depth == 1
        read = [
            (c.topic, t, raw, reader.deserialize(raw, c.msgtype))
            for c, t, raw in reader.messages()
        ]
    assert [(name, t, bytes(raw)) for name, t, raw, _ in read] == [
        (name, t, data) for name, t, _, data in sorted(messages, key=lambda m: m[1])
    ]
    state = next(decoded for name, _, _, decoded in read if name == "/joint_states")
    assert (
        list(state.position) == [float(j) for j in range(7)]
        and state.header.frame_id == "iiwa_link_0"
    )
    metrics = next(decoded for name, _, _, decoded in read if name == "/rcm_planner/metrics")
    assert (metrics.iterations, metrics.waypoints, metrics.max_rcm_error) == (12, 56, 0.0009)

    ours = BagReader(bag)
    assert ours.message_count == len(messages) and ours.topics[
        "/robot_description"
    ].offered_qos_profiles == [LATCHED]
    assert [m.publish_time for m in ours.messages()] == sorted(m[1] - 1000 for m in messages)


@pytest.mark.parametrize("split", [{"max_file_size": 4000}, {"max_file_duration": 0.1}])
def test_bag_splits_into_files_that_rosbags_reads_as_one(tmp_path, split):
    bag = tmp_path / "split"
    messages = write_sample(bag, chunk_size=512, **split)
    files = sorted(bag.glob("*.mcap"))
    assert len(files) > 2
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == [f"split_{i}.mcap" for i in range(len(files))]
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"] == len(messages)
    for file in files:
        validate_mcap(file)
    with AnyReader([bag]) as reader:
        assert [t for _, t, _ in reader.messages()] == sorted(m[1] for m in messages)
    assert [m.log_time for m in BagReader(bag).messages()] == sorted(m[1] for m in messages)


def test_writer_refuses_existing_unwritable_and_bad_settings(tmp_path):
    (tmp_path / "taken").mkdir()
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "taken")
    (tmp_path / "file").write_text("")
    with pytest.raises(BagError, match="cannot create bag directory .*Not a directory"):
        BagWriter(tmp_path / "file" / "bag")
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "gz", compression="gzip")
    assert not (tmp_path / "gz").exists()


def test_repair_finishes_what_a_killed_recorder_left(tmp_path):
    """Snapshots of the file at every flush are what SIGKILL leaves; cut in the middle of the
    last chunk, what it leaves when it strikes while a chunk is being written."""
    writer = BagWriter(tmp_path / "live", chunk_size=1 << 20)
    for name, msgtype in TYPES.items():
        writer.add_topic(topic(name, msgtype))
    live = tmp_path / "live" / "live_0.mcap"
    snapshots = [(0, live.read_bytes())]  # killed before the first flush
    for i, (name, log_time, message) in enumerate(sorted(sample_messages(), key=lambda m: m[1])):
        writer.write(name, serialize_message(message), log_time)
        if i % 10 == 9:
            writer.flush()
            snapshots.append((i + 1, live.read_bytes()))
    writer.close()
    original = [(m.topic, m.log_time, m.data) for m in BagReader(tmp_path / "live").messages()]
    previous = (0, b"")
    for count, data in snapshots:
        for size, expected in (
            (len(data), count),
            ((len(previous[1]) + len(data)) // 2, previous[0]),
        ):
            bag = tmp_path / f"crash_{count}_{size}"
            bag.mkdir()
            (bag / f"{bag.name}_0.mcap").write_bytes(data[:size])
            with pytest.raises(BagError, match="rcm bag repair"):
                BagReader(bag)
            assert rcm(["bag", "repair", str(bag)]) == 0
            validate_mcap(bag / f"{bag.name}_0.mcap")
            recovered = [(m.topic, m.log_time, m.data) for m in BagReader(bag).messages()]
            assert recovered == original[:expected]
            with AnyReader([bag]) as reader:
                assert sum(c.msgcount for c in reader.connections) == expected
                # The channels came with the first chunk, also those without a message yet.
                assert {c.topic for c in reader.connections} == (set(TYPES) if expected else set())
            assert (
                yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"][
                    "message_count"
                ]
                == expected
            )
        previous = (count, data)
    before = (bag / "metadata.yaml").read_text()
    assert repair_bag(bag).repaired == [] and (bag / "metadata.yaml").read_text() == before


def test_repair_refuses_what_it_cannot_repair(tmp_path, capsys):
    assert rcm(["bag", "repair", str(tmp_path / "missing")]) == 1
    assert rcm(["bag", "repair", str(tmp_path)]) == 1
    (tmp_path / "notes_0.mcap").write_text("not an MCAP file")
    assert rcm(["bag", "repair", str(tmp_path)]) == 1
    assert (tmp_path / "notes_0.mcap").read_text() == "not an MCAP file"
    errors = capsys.readouterr().err
    assert (
        "no such bag directory" in errors
        and "no .mcap file" in errors
        and "not an MCAP file" in errors
    )


def stamp_of(nanoseconds: int):
    from builtin_interfaces.msg import Time

    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def test_inspect_reports_topics_rcm_and_tracking_errors(tmp_path, capsys):
    from builtin_interfaces.msg import Duration
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from rcm_planner.bag.inspection import execution
    from rcm_planner.bag.sessions import Port
    from rcm_planner.core import JOINT_NAMES, RobotModel, load_problem, tool_geometry

    problem = load_problem("seed_strict")
    writer = BagWriter(tmp_path / "run")
    writer.add_topic(topic("/joint_states", "sensor_msgs/msg/JointState"))
    writer.add_topic(topic("/iiwa/active_trajectory", "trajectory_msgs/msg/JointTrajectory"))
    start, goal, offset = problem.start, problem.goal, np.array([0, 0, 0, 0.02, 0, 0, 0])
    reference = JointTrajectory(
        joint_names=JOINT_NAMES[::-1],
        points=[  # another joint order
            JointTrajectoryPoint(
                positions=list((start + s * (goal - start))[::-1]),
                time_from_start=Duration(sec=int(2 * s), nanosec=round(2e9 * s) % 1_000_000_000),
            )
            for s in np.linspace(0, 1, 5)
        ],
    )
    reference.header.stamp = stamp_of(T0 + 500_000_000)  # when the simulator started it
    writer.write("/iiwa/active_trajectory", serialize_message(reference), T0 + 520_000_000)
    executed = []
    for i in range(300):  # 100 Hz; moving from 0.5 s to 2.5 s, 0.02 rad off on joint 4 meanwhile
        since = 5_000_000 + 10_000_000 * i  # ns; never on a trajectory point
        moving = 500_000_000 <= since <= 2_500_000_000
        q = (
            start
            + np.clip((since * 1e-9 - 0.5) / 2, 0, 1) * (goal - start)
            + (offset if moving else 0)
        )
        state = JointState(name=JOINT_NAMES, position=list(q))
        state.header.stamp = stamp_of(T0 + since)
        writer.write(
            "/joint_states", serialize_message(state), T0 + since + 3_000_000
        )  # received later
        if moving:
            executed.append(q)
    writer.close()
    data, port = RobotModel().create_data(), problem.constraint.point
    rcm_errors = [tool_geometry(*data.tool(q), port).rcm_distance for q in executed]
    result = execution(BagReader(tmp_path / "run"), Port(port, 0.01))
    # No /rcm_planner/plan_info: phases unknown, every joint state while executing is judged.
    assert (len(result.trajectories), result.samples) == (1, len(executed))
    assert not result.phases_known and result.rcm_max == pytest.approx(max(rcm_errors))
    assert (result.rcm_mean, result.tracking_max) == pytest.approx((np.mean(rcm_errors), 0.02))
    assert result.tracking_mean == pytest.approx(0.02 / 7)
    assert result.worst_joint == "iiwa_joint_4"
    assert rcm(["inspect", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "/joint_states" in out and "sensor_msgs/msg/JointState" in out and "300" in out
    assert "duration:  2.990 s" in out and f"max {max(rcm_errors) * 1e3:.3f} mm" in out
    assert "joint tracking (against each trajectory as the simulator executed it" in out
    assert "max 20.000 mrad (iiwa_joint_4)" in out and "phases unknown" in out
    assert "scene:     seed_patient (the planner's default; the bag names none" in out


def test_cli_gives_clear_errors_for_bad_input(tmp_path, capsys):
    write_sample(tmp_path / "bag")
    assert rcm(["inspect", str(tmp_path / "nothing")]) == 1
    assert rcm(["inspect", str(tmp_path / "bag"), "--problem", "no_such_problem"]) == 2
    assert rcm(["replay", str(tmp_path / "bag"), "--rate", "0"]) == 2
    assert rcm(["replay", str(tmp_path / "bag"), "--start-offset", "99"]) == 2
    assert (
        rcm(["replay", str(tmp_path / "bag"), "--topics", "/nope", "--wait-for-subscribers", "0"])
        == 2
    )
    errors = capsys.readouterr().err
    assert "not a bag directory" in errors and "no_such_problem" in errors and "--rate" in errors
    assert "past the end" in errors and "not in the bag: /nope" in errors
    with pytest.raises(SystemExit):
        rcm(["bag"])  # a maintenance command is required
