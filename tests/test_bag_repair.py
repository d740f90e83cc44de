"""`rcm bag repair` (rcm_planner.bag.repair_bag): what a killed recorder left is finished into a
bag that rosbags reads and the mcap library validates; what it cannot repair is refused and left
as it was."""

import pytest
import yaml
from bag_helpers import TYPES, rcm, sample_messages, topic, validate_mcap
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

from rcm_planner.bag import BagError, BagReader, BagWriter, repair_bag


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
