"""BagWriter: a rosbag2 bag (metadata.yaml v9 + one MCAP, cdr) that a kill or a full disk leaves
readable.

Every chunk (~1 MiB) is flushed to the file as soon as it is finished, so a killed process leaves
all its finished chunks on disk (`impetus-bag reindex` copies them out). While the bag is open a
small reserve stays allocated on its filesystem. When a write fails (disk full, quota, file size
limit) the writer gives the reserve back, cuts the MCAP after its last finished chunk, ends it
there (data end + footer without a summary section: valid MCAP, readers scan it) and writes
metadata.yaml for exactly what was kept. The chunk that did not fit is lost.
"""
from __future__ import annotations

import errno
import os
import tempfile
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.data_stream import RecordBuilder
from mcap.records import DataEnd, Footer
from mcap.writer import CompressionType, Writer

MAGIC = b"\x89MCAP0\r\n"  # the first and last 8 bytes of an MCAP file
CHUNK_SIZE = 1 << 20
RESERVE = 256 << 10  # ends the MCAP and holds metadata.yaml (~1 kB a topic) on a full disk


@dataclass
class Topic:
    name: str
    type: str
    offered_qos_profiles: list
    type_description_hash: str
    serialization_format: str


@dataclass
class Extent:
    """The bag up to byte `offset` of the MCAP: these messages per channel, this time span."""
    offset: int
    counts: dict = field(default_factory=dict)
    start: int = 0
    end: int = 0

    @property
    def messages(self) -> int:
        return sum(self.counts.values())


class BagWriter:
    """Write a rosbag2 bag directory `path` (created here; it must not exist).

    write() and close() raise the OSError that stopped them (also kept in `error`); by then the bag
    is closed as far as it reached the disk: `closed` says whether that worked, `kept` what it holds.
    """

    def __init__(self, path: Path | str, library: str = "impetus_ros"):
        self.path = Path(path)
        self.mcap_path = self.path / f"{self.path.name}.mcap"
        self.topics: dict[int, Topic] = {}
        self.closed = False
        self.error: OSError | None = None
        self._schemas: dict[str, int] = {}
        self._made = [p for p in (self.path, *self.path.parents) if not p.exists()]
        self.path.mkdir(parents=True)
        try:
            # unlinked from the start: a killed process gives it back to the filesystem
            self._reserve = tempfile.TemporaryFile(dir=self.path)
            try:
                os.posix_fallocate(self._reserve.fileno(), 0, RESERVE)
            except OSError as exc:
                if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
                    raise
                # a filesystem that cannot reserve: record anyway, a full disk may then end
                # in a bag only reindex can read
            self._file = open(self.mcap_path, "xb")
            self._mcap = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE)
            self._mcap.start(profile="ros2", library=library)
            self._file.flush()
        except BaseException:
            self._remove()
            raise
        self._all = Extent(self._file.tell())
        self.kept = Extent(self._all.offset)

    def add_topic(self, name: str, msgtype: str, msgdef: str | bytes, *,
                  offered_qos_profiles=(), type_description_hash: str = "",
                  schema_encoding: str = "ros2msg", serialization_format: str = "cdr") -> int:
        """Register a topic; returns the channel id to write() its messages with."""
        if msgtype not in self._schemas:
            data = msgdef.encode() if isinstance(msgdef, str) else msgdef
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, schema_encoding, data)
        qos = list(offered_qos_profiles)
        # the channel metadata rosbag2's MCAP storage writes and reads back
        cid = self._mcap.register_channel(name, serialization_format, self._schemas[msgtype], {
            "offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False),
            "topic_type_hash": type_description_hash})
        self.topics[cid] = Topic(name, msgtype, qos, type_description_hash, serialization_format)
        self._all.counts[cid] = 0
        return cid

    def write(self, cid: int, log_time: int, data: bytes, publish_time: int | None = None):
        if self.error or self.closed:
            raise self.error or ValueError(f"{self.path} is closed")
        before = self._file.tell()
        try:
            self._mcap.add_message(cid, log_time, data,
                                   log_time if publish_time is None else publish_time)
            a = self._all
            a.start = min(a.start, log_time) if a.messages else log_time
            a.end = max(a.end, log_time)
            a.counts[cid] += 1
            if self._file.tell() != before:  # a chunk was finished: put it on disk now
                self._file.flush()
                self.kept = Extent(self._file.tell(), dict(a.counts), a.start, a.end)
        except OSError as exc:
            self._fail(exc)
            raise

    def close(self):
        """Finish the MCAP (last chunk, summary, footer), then write metadata.yaml."""
        if self.error or self.closed:
            return
        self._reserve.close()  # its room is for what follows
        try:
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
                self._metadata(self._all), sort_keys=False)})
            self._mcap.finish()
            self._file.close()
        except OSError as exc:
            self._fail(exc)
            raise
        self.kept = self._all  # the MCAP is complete: reindex rebuilds metadata.yaml from it
        try:
            self._write_metadata(self._all)
        except OSError as exc:
            self.error = exc
            raise
        self.closed = True

    def _fail(self, exc: OSError):
        """Stop at `exc`: end the MCAP after its last chunk on disk, metadata.yaml for that."""
        self.error = exc
        self._reserve.close()
        with suppress(OSError):
            self._file.close()  # what it still buffers lies past the cut anyway
        try:
            with open(self.mcap_path, "r+b") as f:
                f.truncate(self.kept.offset)  # gives back the room the unfinished chunk took
                f.seek(self.kept.offset)
                b = RecordBuilder()
                DataEnd(data_section_crc=0).write(b)
                Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(b)
                f.write(b.end() + MAGIC)
            self._write_metadata(self.kept)
        except OSError:
            return  # left as a killed recording would be: reindexable
        self.closed = True

    def _metadata(self, extent: Extent) -> dict:
        n = extent.messages

        def span():  # a fresh dict each time, or the YAML dump writes anchors and aliases
            return {"starting_time": {"nanoseconds_since_epoch": extent.start if n else 0},
                    "duration": {"nanoseconds": extent.end - extent.start if n else 0}}
        return {
            "version": 9,
            "storage_identifier": "mcap",
            "relative_file_paths": [self.mcap_path.name],
            **span(),
            "message_count": n,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type,
                                    "serialization_format": t.serialization_format,
                                    "offered_qos_profiles": t.offered_qos_profiles,
                                    "type_description_hash": t.type_description_hash},
                 "message_count": extent.counts.get(cid, 0)}
                for cid, t in self.topics.items()],
            "compression_format": "",
            "compression_mode": "",
            "files": [{"path": self.mcap_path.name, **span(), "message_count": n}],
            "custom_data": {},
            "ros_distro": os.environ.get("ROS_DISTRO") or "jazzy",
        }

    def _write_metadata(self, extent: Extent):
        tmp = self.path / "metadata.yaml.tmp"
        try:
            tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": self._metadata(extent)},
                                          sort_keys=False))
            tmp.replace(self.path / "metadata.yaml")  # readers never see half a file
        finally:
            tmp.unlink(missing_ok=True)

    def _remove(self):
        """Undo a failed open: nothing of this bag stays behind."""
        for f in ("_reserve", "_file"):
            with suppress(AttributeError, OSError):
                getattr(self, f).close()
        self.mcap_path.unlink(missing_ok=True)
        for d in self._made:  # deepest first
            with suppress(OSError):
                d.rmdir()
