"""Bag writing and reading (rcm_planner.bag): rosbag2's message definitions and type hashes, bags
that rosbags reads back and the mcap library validates, split bags, and what the writer refuses."""

import os
from pathlib import Path

import pytest
import yaml
from bag_helpers import LATCHED, T0, TYPES, validate_mcap, write_sample
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from rcm_planner.bag import BagError, BagReader, BagWriter, message_definition, type_hash
from rcm_planner.bag.definitions import DefinitionError

SHARE = Path(os.environ["VIRTUAL_ENV"]) / "share"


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
    assert_chunks_schemas_and_channels_are_rosbag2s(bag / "sample_0.mcap", compression)
    assert_metadata_is_rosbag2s(bag, messages)
    assert_rosbags_reads_every_message_as_written(bag, messages)
    assert_bag_reader_reads_every_message_as_written(bag, messages)


def assert_chunks_schemas_and_channels_are_rosbag2s(path: Path, compression: str):
    summary = validate_mcap(path)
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


def assert_metadata_is_rosbag2s(bag: Path, messages: list):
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


def assert_rosbags_reads_every_message_as_written(bag: Path, messages: list):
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


def assert_bag_reader_reads_every_message_as_written(bag: Path, messages: list):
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
