"""Reading rosbag2 MCAP bags without ROS: topics and counts from the MCAP summaries, messages in
log-time order across the bag's files, decoded (mcap-ros2-support) from the bag's own schemas."""

from __future__ import annotations

import heapq
import re
import struct
from collections import Counter
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader, make_reader
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from .writer import BagError, FileInfo, Topic, being_written


class BagMessage(NamedTuple):
    topic: str
    log_time: int  # ns since the epoch
    publish_time: int
    data: bytes  # CDR as received
    sequence: int = 0  # the publisher's sequence number, where the recorder got one


def topic_from_channel(channel: Channel, schema: Schema | None) -> Topic:
    """The Topic that a channel written by rosbag2 (or BagWriter) describes."""
    try:
        qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
    except yaml.YAMLError:
        qos = []  # unreadable QoS: play with defaults, as rosbag2 does
    return Topic(
        channel.topic,
        schema.name if schema else "",
        schema.data.decode() if schema else "",
        channel.metadata.get("topic_type_hash", ""),
        qos if isinstance(qos, list) else [],
        channel.message_encoding,
    )


def _index(path: Path) -> int:
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return int(match.group(1)) if match else 0


def mcap_files(bag_dir: Path) -> list[Path]:
    """The .mcap files of a bag directory in recording order (<name>_0.mcap, <name>_1.mcap,
    ...)."""
    return sorted(Path(bag_dir).glob("*.mcap"), key=lambda p: (_index(p), p.name))


def summarize(path: Path) -> tuple[FileInfo, dict[str, Topic]]:
    """Counts, times and topics of one finished MCAP file, from its summary."""
    try:
        stream = open(path, "rb")
    except OSError as error:
        raise BagError(f"cannot read {path}: {error.strerror or error}") from None
    with stream:
        try:
            summary = SeekingReader(stream).get_summary()
        except (McapError, OSError, ValueError, struct.error):  # no footer: cut off
            summary = None
    if summary is None or summary.statistics is None:
        if being_written(path):
            raise BagError(
                f"{path} is being recorded: its summary is written when the recorder stops "
                f"({HOW_TO_STOP})"
            )
        raise BagError(
            f"{path} is not a finished MCAP file (no summary): a recorder that was "
            "killed "
            f"leaves it so; `rcm bag repair {path.parent}` finishes it"
        )
    stats = summary.statistics
    topics = {
        c.topic: topic_from_channel(c, summary.schemas.get(c.schema_id))
        for c in summary.channels.values()
    }
    counts = Counter(
        {
            summary.channels[i].topic: n
            for i, n in stats.channel_message_counts.items()
            if i in summary.channels
        }
    )
    info = FileInfo(
        path.name, stats.message_count, stats.message_start_time, stats.message_end_time, counts
    )
    return info, topics


HOW_TO_STOP = (
    "Ctrl-C the bring-up, or call the recorder's ~/stop service: `ros2 service call "
    "/recorder_node/stop std_srvs/srv/Trigger`"
)


def _bags_in(directory: Path) -> str:
    """Where the bags one or two levels below a directory are ("; ... bags below it: ..."), or
    "" (out/demo holds its bag in bag/, out/ its runs' in bags/<time>/)."""
    found = sorted(
        {str(f.parent) for pattern in ("*/*.mcap", "*/*/*.mcap") for f in directory.glob(pattern)}
    )
    return f"; the bags below it: {', '.join(found[:5])}" if found else ""


class BagReader:
    """A bag: a rosbag2 directory (its metadata.yaml, if any, names the files) or one .mcap
    file."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.is_dir():
            self.files = self._listed_files() or mcap_files(self.path)
            if not self.files:
                below = _bags_in(self.path)
                raise BagError(f"{self.path}: no .mcap file in this directory{below}")
        elif self.path.is_file() and self.path.suffix == ".mcap":
            self.files = [self.path]
        elif not self.path.exists():
            raise BagError(f"{self.path}: no such file or directory")
        else:
            raise BagError(f"{self.path}: not a bag directory or .mcap file")
        self.topics: dict[str, Topic] = {}
        self.file_infos: list[FileInfo] = []
        for file in self.files:
            info, topics = summarize(file)
            self.file_infos.append(info)
            for name, topic in topics.items():
                self.topics.setdefault(name, topic)
        self.counts = sum((info.topic_counts for info in self.file_infos), Counter())
        self.message_count = sum(info.message_count for info in self.file_infos)
        used = [info for info in self.file_infos if info.message_count]
        self.start = min((info.start for info in used), default=0)
        self.end = max((info.end for info in used), default=0)

    def _listed_files(self) -> list[Path]:
        metadata = self.path / "metadata.yaml"
        if not metadata.is_file():
            return []
        try:
            names = yaml.safe_load(metadata.read_text())["rosbag2_bagfile_information"][
                "relative_file_paths"
            ]
            return [self.path / Path(name).name for name in names]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as error:
            raise BagError(
                f"{metadata} is not rosbag2 metadata ({error}): `rcm bag repair "
                f"{self.path}` rewrites it"
            ) from None

    @property
    def duration(self) -> float:
        return (self.end - self.start) * 1e-9

    def messages(
        self, topics: Iterable[str] | None = None, start_time: int | None = None
    ) -> Iterator[BagMessage]:
        """Messages (optionally of `topics`, from log time `start_time` on) in log-time order."""
        topics = None if topics is None else list(topics)

        def read(path: Path) -> Iterator[BagMessage]:
            with open(path, "rb") as stream:
                for _, channel, message in SeekingReader(stream).iter_messages(
                    topics, log_time_order=True, starting_at=start_time
                ):
                    yield BagMessage(
                        channel.topic,
                        message.log_time,
                        message.publish_time,
                        message.data,
                        message.sequence,
                    )

        return self._merged(read)

    def decoded(self, topics: Iterable[str]) -> Iterator[tuple[str, int, object]]:
        """(topic, log time, message decoded from the bag's schema) in log-time order."""
        topics = list(topics)

        def read(path: Path) -> Iterator[tuple[str, int, object]]:
            with open(path, "rb") as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                for _, channel, message, decoded in reader.iter_decoded_messages(
                    topics, log_time_order=True
                ):
                    yield channel.topic, message.log_time, decoded

        return self._merged(read, key=lambda item: item[1])

    def _merged(self, read, key=lambda message: message.log_time):
        # Files follow one another in time, but a message received just before a split may carry a
        # later time than one just after it: merge rather than chain.
        try:
            yield from heapq.merge(*(read(path) for path in self.files), key=key)
        except OSError as error:
            raise BagError(f"cannot read {self.path}: {error.strerror or error}") from None
        except (McapError, ValueError) as error:  # a damaged chunk, a schema that does not parse
            raise BagError(f"cannot read {self.path}: {error}") from None
