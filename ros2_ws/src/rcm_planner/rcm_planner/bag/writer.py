"""Writing rosbag2 bags without ROS: a directory with metadata.yaml and <name>_<i>.mcap files.

The files are what rosbag2 (Jazzy) writes with its MCAP storage, so `ros2 bag info/play` and
Foxglove read them as they are: profile `ros2`, one `ros2msg` schema per type (see definitions.py),
one `cdr` channel per topic with the `offered_qos_profiles` and `topic_type_hash` metadata, log and
publish times in ns, compressed chunks with CRCs and message indexes, a summary with statistics
(rosbag2 plays in log-time order from the indexes), and the `rosbag2` metadata record.
"""

from __future__ import annotations

import fcntl
import os
from collections import Counter
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

METADATA_VERSION = 9
ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"
COMPRESSIONS = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
# Bounded so that a killed recorder loses little: a chunk reaches the file when full or flushed.
DEFAULT_CHUNK_SIZE = 256 * 1024
LIBRARY = "rcm_planner.bag (mcap-python)"


class BagError(RuntimeError):
    """A bag cannot be written, read or repaired; the message names the file and the reason."""


@dataclass
class Topic:
    """A recorded topic. `offered_qos_profiles` are the publishers' QoS in rosbag2's version 9
    form (see qos_profile); `definition` is the full ros2msg text; `type_hash` RIHS01_<hex>."""

    name: str
    type: str
    definition: str
    type_hash: str
    offered_qos_profiles: list[dict] = field(default_factory=list)
    serialization_format: str = "cdr"


def qos_profile(
    history: str,
    depth: int,
    reliability: str,
    durability: str,
    deadline_ns: int,
    lifespan_ns: int,
    liveliness: str,
    liveliness_lease_duration_ns: int,
    avoid_ros_namespace_conventions: bool = False,
) -> dict:
    """One offered QoS profile as rosbag2 writes it since metadata version 9: policies as rmw's
    strings ('keep_last', 'reliable', 'transient_local', 'automatic', ...), durations in
    sec/nsec."""

    def duration(ns: int) -> dict:
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {
        "history": history,
        "depth": depth,
        "reliability": reliability,
        "durability": durability,
        "deadline": duration(deadline_ns),
        "lifespan": duration(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": avoid_ros_namespace_conventions,
    }


@dataclass
class FileInfo:
    """What metadata.yaml says about one file of the bag."""

    path: str  # relative to the bag directory
    message_count: int = 0
    start: int = 0  # first log time, ns since the epoch
    end: int = 0  # last log time
    topic_counts: Counter = field(default_factory=Counter)

    def add(self, topic: str, log_time: int) -> None:
        self.start = log_time if self.message_count == 0 else min(self.start, log_time)
        self.end = max(self.end, log_time)
        self.message_count += 1
        self.topic_counts[topic] += 1


def bag_metadata(topics: list[Topic], files: list[FileInfo]) -> dict:
    """The `rosbag2_bagfile_information` map, every key of version 9 in rosbag2's order."""
    used = [f for f in files if f.message_count]
    start = min((f.start for f in used), default=0)
    end = max((f.end for f in used), default=0)
    counts = sum((f.topic_counts for f in files), Counter())
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": t.offered_qos_profiles,
                    "type_description_hash": t.type_hash,
                },
                "message_count": counts[t.name],
            }
            for t in topics
        ],
        # rosbag2's own (file or message) compression is off: MCAP compresses the chunks.
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start},
                "duration": {"nanoseconds": f.end - f.start},
                "message_count": f.message_count,
            }
            for f in files
        ],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }


class _Dumper(yaml.SafeDumper):
    def ignore_aliases(self, data) -> bool:
        return (
            True  # equal QoS profiles are written out each time, as rosbag2 does, not as &id/*id
        )


def _dump(data) -> str:
    return yaml.dump(
        data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, allow_unicode=True
    )


def write_metadata(bag_dir: Path, metadata: dict) -> None:
    """metadata.yaml, replaced atomically so that a crash never leaves half a file."""
    target = Path(bag_dir) / "metadata.yaml"
    temporary = target.with_suffix(".yaml.tmp")
    try:
        temporary.write_text(_dump({"rosbag2_bagfile_information": metadata}))
        temporary.replace(target)
    except OSError as error:
        raise BagError(f"cannot write {target}: {error.strerror or error}") from None


@contextmanager
def _writing(path: Path):
    try:
        yield
    except OSError as error:
        raise BagError(f"cannot write {path}: {error.strerror or error}") from error


def being_written(path: Path) -> bool:
    """Whether a running BagWriter, of any process, has the file open."""
    try:
        with open(path, "rb") as stream:
            fcntl.flock(stream, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    return False


class McapFile:
    """One MCAP file of a bag, open for writing. OSErrors come out as BagError."""

    def __init__(
        self, path: Path, compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_SIZE
    ):
        self.path = Path(path)
        self.info = FileInfo(self.path.name)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        with _writing(self.path):
            self._stream = open(self.path, "xb")
            # Held until closed or the process dies: `rcm bag repair` keeps off a file being
            # written. (Best effort: on a file system without locks only that guard is lost.)
            with suppress(OSError):
                fcntl.flock(self._stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
            self._mcap = McapWriter(
                self._stream,
                chunk_size=chunk_size,
                compression=COMPRESSIONS[compression],
                enable_data_crcs=True,
            )
            self._mcap.start(profile="ros2", library=LIBRARY)
            self._stream.flush()  # a file killed before its first chunk is still an MCAP file

    @property
    def size(self) -> int:
        """Bytes in the file so far (the open chunk not counted)."""
        return self._stream.tell()

    def add_topic(self, topic: Topic) -> None:
        with _writing(self.path):
            if topic.type not in self._schemas:
                self._schemas[topic.type] = self._mcap.register_schema(
                    topic.type, "ros2msg", topic.definition.encode()
                )
            self._channels[topic.name] = self._mcap.register_channel(
                topic.name,
                topic.serialization_format,
                self._schemas[topic.type],
                {
                    "offered_qos_profiles": _dump(topic.offered_qos_profiles),
                    "topic_type_hash": topic.type_hash,
                },
            )

    def write(
        self, topic: str, data: bytes, log_time: int, publish_time: int, sequence: int = 0
    ) -> None:
        with _writing(self.path):
            self._mcap.add_message(self._channels[topic], log_time, data, publish_time, sequence)
        self.info.add(topic, log_time)

    def flush(self) -> None:
        """Writes the open chunk and hands everything to the OS: a killed process loses nothing
        written before. (No fsync: it would stall the caller; a power cut is not our failure
        model.)"""
        with _writing(self.path):
            self._mcap.flush()

    def finish(self, metadata: dict) -> None:
        """Summary, indexes, statistics and footer; `metadata` goes in the `rosbag2` record, as
        rosbag2 writes it for readers of a lone .mcap file."""
        with _writing(self.path):
            try:
                self._mcap.flush()
                self._mcap.add_metadata("rosbag2", {"serialized_metadata": _dump(metadata)})
                self._mcap.finish()
            finally:
                self._stream.close()

    def close(self) -> None:
        """Closes without a summary (after a failure); what was flushed stays repairable."""
        with suppress(OSError):  # buffered bytes that cannot be written are lost either way
            self._stream.close()


class BagWriter:
    """A rosbag2 bag directory being written. Creates `path` (never an existing one), then
    `<name>_0.mcap`; a new file starts when the current one reaches `max_file_size` bytes or
    spans `max_file_duration` seconds (0: never). `close()` finalises everything and writes
    metadata.yaml; after a BagError the bag is left for `rcm bag repair`."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        compression: str = "zstd",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        max_file_size: int = 0,
        max_file_duration: float = 0.0,
    ):
        if compression not in COMPRESSIONS:
            raise ValueError(
                f"compression must be one of {', '.join(COMPRESSIONS)}, not {compression!r}"
            )
        self.path = Path(path)
        self._compression, self._chunk_size = compression, chunk_size
        self._max_size, self._max_duration = max_file_size, int(max_file_duration * 1e9)
        self._topics: dict[str, Topic] = {}
        self._done: list[FileInfo] = []
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise BagError(f"{self.path} exists already (a bag is never overwritten)") from None
        except OSError as error:
            raise BagError(
                f"cannot create bag directory {self.path}: {error.strerror or error}"
            ) from None
        self._file = self._open_file()

    def _open_file(self) -> McapFile:
        return McapFile(
            self.path / f"{self.path.name}_{len(self._done)}.mcap",
            self._compression,
            self._chunk_size,
        )

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self._done) + self._file.info.message_count

    def add_topic(self, topic: Topic) -> None:
        if topic.name in self._topics:
            raise ValueError(f"topic {topic.name} is already in the bag")
        self._file.add_topic(topic)
        self._topics[topic.name] = topic

    def write(
        self,
        topic: str,
        data: bytes,
        log_time: int,
        publish_time: int | None = None,
        sequence: int = 0,
    ) -> None:
        """One serialized (CDR) message; times in ns since the epoch."""
        info = self._file.info
        if info.message_count and (
            (self._max_size and self._file.size >= self._max_size)
            or (self._max_duration and log_time - info.start >= self._max_duration)
        ):
            self._split()
        self._file.write(
            topic, data, log_time, log_time if publish_time is None else publish_time, sequence
        )

    def flush(self) -> None:
        self._file.flush()

    def _metadata(self) -> dict:
        return bag_metadata(list(self._topics.values()), [*self._done, self._file.info])

    def _split(self) -> None:
        self._file.finish(self._metadata())
        self._done.append(self._file.info)
        # Describe the finished files now, so that they are a bag even if the process dies.
        write_metadata(self.path, bag_metadata(list(self._topics.values()), self._done))
        self._file = self._open_file()
        for topic in self._topics.values():
            self._file.add_topic(topic)

    def close(self) -> dict:
        """Finalises the open file and writes metadata.yaml; returns the metadata."""
        metadata = self._metadata()
        self._file.finish(metadata)
        write_metadata(self.path, metadata)
        return metadata

    def abort(self) -> None:
        """Closes the open file as it is (after a failure)."""
        self._file.close()
