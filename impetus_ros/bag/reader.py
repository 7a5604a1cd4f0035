"""Reading a rosbag2 bag of the node's topics: the topic names, one place that opens a bag (and
turns whatever is wrong with it into a BagError that says what to do), and a topic's messages."""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from . import BagError

POSES = "/particles/poses"
BODIES = "/bodies/poses"
CLOUD = "/particles/cloud"
MARKERS = "/particles/markers"
DIAGNOSTICS = "/diagnostics"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@contextmanager
def opened(bag: Path):
    """An open rosbags Reader on `bag`; a BagError where it cannot be read."""
    bag = Path(bag)
    fix = f"run impetus-bag reindex {bag}"
    if not bag.is_dir():
        raise BagError(f"{bag}: " + ("not a bag directory" if bag.exists()
                                     else "no such bag directory"))
    if not (bag / "metadata.yaml").is_file():
        if any(bag.glob("*.mcap")):
            raise BagError(f"{bag}: no metadata.yaml (was the recording killed?): {fix}")
        raise BagError(f"{bag}: not a bag (no metadata.yaml, no .mcap file)")
    if not any(bag.glob("*.mcap")):  # nothing a reindex could recover either
        raise BagError(f"{bag}: metadata.yaml but no .mcap file: the recording's data is missing")
    r = Reader(bag)
    try:
        r.open()
    except (ReaderError, OSError, ValueError, KeyError) as exc:  # also a file cut short
        why = " ".join(str(exc).split())[:200]  # one line: a YAML error spans several
        raise BagError(f"{bag}: cannot be read ({why}): {fix}") from None
    try:
        yield r
    except ReaderError as exc:  # damage further in
        raise BagError(f"{bag}: cannot be read ({exc}): {fix}") from None
    finally:
        r.close()


def connections(reader, topic: str) -> list:
    return [c for c in reader.connections if c.topic == topic]


def messages(reader, *topics: str):
    """(connection, log time, raw bytes) of every message on ``topics``, in log-time order; none
    when the bag has none of them (rosbags reads an empty connection list as all of them)."""
    conns = [c for t in topics for c in connections(reader, t)]
    return reader.messages(connections=conns) if conns else iter(())
