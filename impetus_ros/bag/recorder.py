"""impetus-record: record topics raw into a rosbag2 bag (metadata.yaml v9 + MCAP, cdr).

    impetus-record -o output/bag   # the node's topics (--help lists them)
    impetus-record -o run --topics /clock particles/poses 'colliders/*/wrench' --duration 10

Like `ros2 bag record`: it subscribes to serialized messages (no decode), with the QoS the
publisher offers, and stores those offered QoS profiles so `ros2 bag play` can reproduce them.
A `*` in a topic stands for one name level: every topic of the graph it matches is recorded, as
it shows up (`colliders/*/wrench`: each collider's wrench). Timestamps are receive times (ns,
system clock). SIGINT/SIGTERM close the bag cleanly. Each finished MCAP chunk (~1 MiB) goes to
disk at once, so a killed recording keeps its complete chunks: `impetus-bag reindex BAG` (or
`ros2 bag reindex`) rebuilds the bag from them. When the disk fills up, the recorder stops and
closes the bag at its last complete chunk (readable, metadata.yaml written) and exits with
status 2.
"""
from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.utilities import remove_ros_args

from .reader import TYPESTORE
from .writer import BagWriter

DEFAULT_TOPICS = ("particles/poses", "particles/cloud", "particles/markers", "bodies/poses",
                  "colliders/*/wrench", "sensors/*/*", "/clock", "/diagnostics")
ANY_NAME = "impetus_any_name"  # stands for `*` while rclpy resolves a pattern


def _time(d) -> dict:
    return {"sec": d.nanoseconds // 1_000_000_000, "nsec": d.nanoseconds % 1_000_000_000}


def offered_qos(q: QoSProfile) -> dict:
    """An rclpy QoS profile as rosbag2 v9 metadata writes it (policies by lower-case name)."""
    return {"history": q.history.name.lower(), "depth": q.depth,
            "reliability": q.reliability.name.lower(), "durability": q.durability.name.lower(),
            "deadline": _time(q.deadline), "lifespan": _time(q.lifespan),
            "liveliness": q.liveliness.name.lower(),
            "liveliness_lease_duration": _time(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": q.avoid_ros_namespace_conventions}


class Recorder(Node):
    """Record `topics` into the new bag directory `out` (OSError if it cannot be created).

    A failed write stops the recording: `error` holds it, and the bag is closed as far as it
    reached the disk (see BagWriter).
    """

    def __init__(self, out: Path, topics, **kwargs):
        self.bag = BagWriter(out)
        super().__init__("impetus_recorder", **kwargs)
        self.wanted = [self.resolve_topic_name(t) for t in topics if "*" not in t]
        self.patterns = [self.topic_pattern(t) for t in topics if "*" in t]
        self.connections = {}
        self.counts = {}
        self.error: OSError | None = None
        self._subs = []
        self.create_timer(0.1, self.discover)
        self.discover()

    def topic_pattern(self, topic: str) -> re.Pattern:
        """The resolved names a topic with `*` (one name level each) stands for."""
        resolved = self.resolve_topic_name(topic.replace("*", ANY_NAME))
        return re.compile(re.escape(resolved).replace(ANY_NAME, "[^/]+"))

    def discover(self):
        """Subscribe to each wanted topic (and each topic of the graph a pattern matches) once a
        publisher shows up, with that publisher's QoS."""
        graph = ([name for name, _ in self.get_topic_names_and_types()
                  if any(p.fullmatch(name) for p in self.patterns)] if self.patterns else [])
        for topic in self.wanted + graph:
            if topic in self.connections:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if infos:
                self.subscribe(topic, infos)

    def subscribe(self, topic: str, infos) -> None:
        ros_type = infos[0].topic_type  # e.g. geometry_msgs/msg/PoseArray
        pkg, _, name = ros_type.split("/")
        module = __import__(f"{pkg}.msg", fromlist=[name])
        msg_type = getattr(module, name)
        qos = QoSProfile(depth=100, reliability=infos[0].qos_profile.reliability,
                         durability=infos[0].qos_profile.durability)
        msgdef, _ = TYPESTORE.generate_msgdef(ros_type, ros_version=2)
        h = infos[0].topic_type_hash  # the hash on the graph, as rosbag2 records it
        rihs01 = (f"RIHS{h.version:02d}_{h.value.hex()}" if h.version == 1
                  else TYPESTORE.hash_rihs01(ros_type))
        cid = self.bag.add_topic(topic, ros_type, msgdef, type_description_hash=rihs01,
                                 offered_qos_profiles=[offered_qos(i.qos_profile)
                                                       for i in infos])
        self.connections[topic] = cid
        self.counts[topic] = 0
        self._subs.append(self.create_subscription(
            msg_type, topic, lambda data, c=cid, t=topic: self.write(c, t, data), qos, raw=True))
        self.get_logger().info(f"recording {topic} [{ros_type}]")

    def write(self, cid, topic, data: bytes):
        if self.error:
            return
        try:
            self.bag.write(cid, time.time_ns(), data)
        except OSError as exc:
            self.error = exc
            return
        self.counts[topic] += 1

    def close(self):
        try:
            self.bag.close()
        except OSError as exc:
            self.error = exc


def failure(out: Path, bag: BagWriter, exc: OSError) -> str:
    """One line: what stopped the recording and what state the bag is in."""
    where = f"impetus-record: cannot write {out}: {exc.strerror or exc}"
    if bag.closed:
        return (f"{where}; stopped and closed the bag at its last complete chunk, readable "
                f"({bag.kept.messages} messages)")
    return f"{where}; the bag is not closed: run impetus-bag reindex {out} on a disk with room"


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    ap = argparse.ArgumentParser(prog="impetus-record", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", default=None,
                    help="bag directory (must not exist; default: impetus_DATE-TIME)")
    ap.add_argument("--topics", nargs="+", default=list(DEFAULT_TOPICS),
                    help="topics to record, * for one name level (default: "
                         f"{' '.join(DEFAULT_TOPICS)})")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many wall s")
    args = ap.parse_args(remove_ros_args(argv)[1:])
    if args.output is not None and not args.output.strip():
        print("impetus-record: -o/--output is empty: name the bag directory to create",
              file=sys.stderr)
        return 2
    out = Path(args.output or time.strftime("impetus_%Y_%m_%d-%H_%M_%S"))
    try:
        taken = out.is_symlink() or out.exists()  # its errors (a name too long, a loop) say why
    except OSError as exc:
        print(f"impetus-record: cannot create bag {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if taken:
        print(f"impetus-record: {out} exists; choose a new bag directory", file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    try:
        rec = Recorder(out, args.topics)
    except OSError as exc:
        print(f"impetus-record: cannot create bag {out}: {exc.strerror or exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    end = time.monotonic() + args.duration if args.duration else None
    try:
        while rclpy.ok() and rec.error is None and (end is None or time.monotonic() < end):
            rclpy.spin_once(rec, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
        # SIGINT shut the context down while its KeyboardInterrupt was lost (raised inside a
        # finalizer, which Python ignores): the next spin met the dead context. A clean stop.
    finally:
        rec.close()
        kept = rec.bag.kept.counts
        summary = ", ".join(f"{t}: {kept.get(c, 0)}" for t, c in rec.connections.items())
        print(f"impetus-record: wrote {out} ({summary or 'no topics found'})")
        rec.destroy_node()
        rclpy.try_shutdown()
    if rec.error:
        print(failure(out, rec.bag, rec.error), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
