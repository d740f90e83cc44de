"""Finishing a bag whose recorder died: every chunk that reached the file is kept, the file gets
its summary, indexes and statistics back, and metadata.yaml is rebuilt from all the bag's files."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Chunk, DataEnd, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC

from .reader import HOW_TO_STOP, mcap_files, summarize, topic_from_channel
from .writer import (
    COMPRESSIONS,
    BagError,
    McapFile,
    Topic,
    bag_metadata,
    being_written,
    write_metadata,
)


@dataclass
class RepairReport:
    path: Path
    message_count: int = 0  # in the whole bag afterwards
    repaired: list[str] = field(default_factory=list)  # files that were rebuilt
    recovered: int = 0  # messages in the rebuilt files
    dropped_bytes: int = 0  # unreadable tails (the chunk being written when the process died)
    bad_chunks: int = 0  # chunks whose CRC or compression was broken


class _Salvage:
    """The readable part of an unfinished MCAP file, copied chunk by chunk into a new file."""

    def __init__(self, path: Path):
        self.path = path
        self.target = path.with_name(path.name + ".repairing")
        self.target.unlink(missing_ok=True)  # left by an interrupted repair
        self.file: McapFile | None = None
        self.topics: dict[str, Topic] = {}
        self.bad_chunks = 0
        self._channels: dict[int, Channel] = {}
        self._schemas: dict[int, Schema] = {}
        self.dropped_bytes = 0

    def copy(self) -> None:
        size = self.path.stat().st_size
        end = 0
        with open(self.path, "rb") as stream:
            if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
                raise BagError(f"{self.path} is not an MCAP file: left as it is")
            stream.seek(0)
            try:
                for record in StreamReader(
                    stream, emit_chunks=True, record_size_limit=size
                ).records:
                    if isinstance(record, DataEnd):  # complete up to its summary
                        end = size
                        break
                    if isinstance(record, Chunk):
                        self._copy_chunk(record)
                    else:
                        self._take(record)
                    end = stream.tell()
            except BagError:  # writing the new file failed
                raise
            except Exception:  # any unparsable record is where the readable data ends
                pass
        self.dropped_bytes = size - end
        if self.file is None:  # not one whole chunk: an empty file, still a valid one
            self._open("zstd")

    def _open(self, compression: str) -> None:
        self.file = McapFile(self.target, compression)
        self.file.info.path = self.path.name  # described by the name it will have

    def _copy_chunk(self, chunk: Chunk) -> None:
        if self.file is None:
            self._open(chunk.compression if chunk.compression in COMPRESSIONS else "none")
        try:
            records = breakup_chunk(chunk, validate_crc=True)
        except (
            Exception
        ):  # CRC mismatch, undecodable (mcap, zstd, lz4 errors): lose this chunk only
            self.bad_chunks += 1
            return
        for record in records:
            self._take(record)

    def _take(self, record) -> None:
        if self.file is None and isinstance(record, (Channel, Message)):  # an unchunked file
            self._open("zstd")
        if isinstance(record, Schema):
            self._schemas[record.id] = record
        elif isinstance(record, Channel):
            self._channels[record.id] = record
            if record.topic not in self.topics:
                topic = topic_from_channel(record, self._schemas.get(record.schema_id))
                self.file.add_topic(topic)
                self.topics[topic.name] = topic
        elif isinstance(record, Message) and record.channel_id in self._channels:
            self.file.write(
                self._channels[record.channel_id].topic,
                record.data,
                record.log_time,
                record.publish_time,
                record.sequence,
            )

    def finish(self, metadata: dict) -> None:
        self.file.finish(metadata)
        self.target.replace(self.path)

    def discard(self) -> None:
        if self.file is not None:
            self.file.close()
        self.target.unlink(missing_ok=True)


def repair_bag(path: str | Path) -> RepairReport:
    """Finishes every unfinished .mcap file of the bag at `path` (its directory, or one of its
    files) in place and rewrites metadata.yaml. A finished bag is left as it is, but for
    metadata.yaml, which is written anew."""
    path = Path(path)
    bag_dir = path.parent if path.is_file() else path
    if not bag_dir.is_dir():
        raise BagError(f"{path}: no such bag directory")
    files = mcap_files(bag_dir)
    if not files:
        raise BagError(f"{bag_dir}: no .mcap file to repair")
    report = RepairReport(bag_dir)
    infos, topics, salvaged = [], {}, []
    try:
        for file in files:
            try:
                info, file_topics = summarize(file)
            except BagError:
                if being_written(file):
                    raise BagError(
                        f"{file} is being recorded: stop the recorder first ({HOW_TO_STOP})"
                    ) from None
                salvage = _Salvage(file)
                salvaged.append(salvage)
                salvage.copy()
                info, file_topics = salvage.file.info, salvage.topics
                report.repaired.append(file.name)
                report.recovered += info.message_count
                report.dropped_bytes += salvage.dropped_bytes
                report.bad_chunks += salvage.bad_chunks
            infos.append(info)
            for name, topic in file_topics.items():
                topics.setdefault(name, topic)
        metadata = bag_metadata(list(topics.values()), infos)
        for salvage in salvaged:
            salvage.finish(metadata)
    except OSError as error:
        raise BagError(f"cannot repair {bag_dir}: {error.strerror or error}") from None
    finally:
        for salvage in salvaged:  # nothing left behind by a failed repair; a no-op after success
            salvage.discard()
    write_metadata(bag_dir, metadata)
    report.message_count = metadata["message_count"]
    return report
