"""Rebuild a bag whose recording was killed (or whose metadata.yaml is lost) from its MCAP.

Like `ros2 bag reindex`, it works on any bag; a complete one (metadata.yaml and MCAP read fine)
needs nothing and is left as it is. Otherwise every message of the MCAP's complete chunks is
copied into BAG_reindexed, with the recorded types, message definitions, QoS and type hashes; the
original is never changed. The copy is built in a hidden directory beside it and renamed into
place only when complete (replacing an earlier BAG_reindexed), so a failure leaves nothing behind
and a second run gives the same result.
"""
from __future__ import annotations

import shutil
import struct
import tempfile
from pathlib import Path
from typing import NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from . import BagError
from .reader import TYPESTORE, opened
from .writer import MAGIC, BagWriter

# what reading the cut-off end of a killed recording raises
CUT_OFF = (McapError, EOFError, ValueError, struct.error)


class Reindexed(NamedTuple):
    out: Path | None  # None: the bag was complete, nothing written
    messages: int
    dropped_bytes: int  # the unreadable end of the MCAP (a chunk cut off by the kill)


def is_complete(bag: Path) -> int | None:
    """The message count of a bag that reads fine as it is, else None."""
    try:
        with opened(bag) as r:
            return r.message_count
    except BagError:
        return None


def reindex(bag: Path) -> Reindexed:
    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f"{bag}: " + ("not a bag directory" if bag.exists()
                                     else "no such bag directory"))
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagError(f"{bag}: no .mcap file in it, nothing to reindex")
    if len(files) > 1:
        raise BagError(f"{bag}: {len(files)} MCAP files; reindex rebuilds a bag of one")
    n = is_complete(bag)
    if n is not None:
        return Reindexed(None, n, 0)
    src = files[0]
    with src.open("rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{src}: not an MCAP file (it does not start with the MCAP magic)")
    out = bag.with_name(bag.name + "_reindexed")
    stage = None
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=bag.parent))
        w = BagWriter(stage / out.name)
        try:
            n, good = copy(src, w)
        finally:
            w.close()
        if n == 0:
            raise BagError(f"{src}: no complete chunk with messages, nothing to recover")
        if out.exists() or out.is_symlink():
            out.rename(stage / "previous")  # removed with the stage below
        (stage / out.name).rename(out)
    except OSError as exc:
        raise BagError(f"cannot write {out}: {exc.strerror or exc}") from None
    finally:
        if stage:
            shutil.rmtree(stage, ignore_errors=True)
    return Reindexed(out, n, src.stat().st_size - good)


def copy(src: Path, w: BagWriter) -> tuple[int, int]:
    """Copy the messages of `src` into `w`; (messages, bytes of `src` read without error)."""
    schemas, channels, n, good = {}, {}, 0, 0
    with src.open("rb") as f:
        try:
            # records come in file order; a chunk's records only once all of the chunk is read
            for rec in StreamReader(f).records:
                if isinstance(rec, Schema):
                    schemas.setdefault(rec.id, rec)
                elif isinstance(rec, Channel) and rec.id not in channels:  # again in the summary
                    s = schemas.get(rec.schema_id)
                    if s is None:  # no type to give the topic: rosbag2 cannot hold it
                        continue
                    channels[rec.id] = w.add_topic(
                        rec.topic, s.name, s.data, schema_encoding=s.encoding,
                        serialization_format=rec.message_encoding,
                        offered_qos_profiles=_qos(rec.metadata.get("offered_qos_profiles")),
                        type_description_hash=rec.metadata.get("topic_type_hash")
                        or _known_hash(s.name))
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    w.write(channels[rec.channel_id], rec.log_time, rec.data, rec.publish_time)
                    n += 1
                good = f.tell()
            good = f.tell()  # the whole file, closing magic included
        except CUT_OFF:
            pass  # the end a kill cut off: everything before it is copied
    return n, good


def _qos(text: str | None) -> list:
    try:
        qos = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return qos if isinstance(qos, list) else []


def _known_hash(msgtype: str) -> str:
    try:
        return TYPESTORE.hash_rihs01(msgtype)
    except Exception:  # a type this typestore does not know: rosbag2 leaves the hash empty
        return ""
