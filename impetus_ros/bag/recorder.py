"""impetus-record: record topics raw into a rosbag2 bag (metadata.yaml v9 + MCAP, cdr).

    impetus-record -o output/bag                  # the node's four topics
    impetus-record -o run --topics /clock particles/poses --duration 10

Like `ros2 bag record`: it subscribes to serialized messages (no decode), with the QoS the
publisher offers, and stores those offered QoS profiles so `ros2 bag play` can reproduce them.
Timestamps are receive times (ns, system clock). SIGINT/SIGTERM close the bag cleanly. The MCAP
file is flushed at every closed chunk (~1 MiB), so a killed recording keeps its complete chunks:
`impetus-bag reindex BAG` (or `ros2 bag reindex`) rebuilds metadata.yaml from them.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.utilities import remove_ros_args
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

DEFAULT_TOPICS = ("particles/poses", "particles/markers", "/clock", "/diagnostics")
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _time(d) -> QosTime:
    return QosTime(sec=d.nanoseconds // 1_000_000_000, nsec=d.nanoseconds % 1_000_000_000)


def to_bag_qos(q: QoSProfile) -> Qos:
    """rclpy QoS -> rosbags Qos (both use the rmw enum values)."""
    return Qos(history=QosHistory(int(q.history)), depth=q.depth,
               reliability=QosReliability(int(q.reliability)),
               durability=QosDurability(int(q.durability)), deadline=_time(q.deadline),
               lifespan=_time(q.lifespan), liveliness=QosLiveliness(int(q.liveliness)),
               liveliness_lease_duration=_time(q.liveliness_lease_duration),
               avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions)


class Recorder(Node):
    def __init__(self, out: Path, topics, **kwargs):
        super().__init__("impetus_recorder", **kwargs)
        self.writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.wanted = [self.resolve_topic_name(t) for t in topics]
        self.connections = {}
        self.counts = {}
        self._subs = []
        self._chunks_flushed = 0
        self.create_timer(0.1, self.discover)
        self.discover()

    def discover(self):
        """Subscribe to each wanted topic once a publisher shows up, with that publisher's QoS."""
        for topic in self.wanted:
            if topic in self.connections:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            ros_type = infos[0].topic_type  # e.g. geometry_msgs/msg/PoseArray
            pkg, _, name = ros_type.split("/")
            module = __import__(f"{pkg}.msg", fromlist=[name])
            msg_type = getattr(module, name)
            offered = [to_bag_qos(i.qos_profile) for i in infos]
            qos = QoSProfile(depth=100, reliability=infos[0].qos_profile.reliability,
                             durability=infos[0].qos_profile.durability)
            msgdef, _ = TYPESTORE.generate_msgdef(ros_type, ros_version=2)
            h = infos[0].topic_type_hash  # the hash on the graph, as rosbag2 records it
            rihs01 = (f"RIHS{h.version:02d}_{h.value.hex()}" if h.version == 1
                      else TYPESTORE.hash_rihs01(ros_type))
            conn = self.writer.add_connection(topic, ros_type, msgdef=msgdef, rihs01=rihs01,
                                              offered_qos_profiles=offered)
            self.connections[topic] = conn
            self.counts[topic] = 0
            self._subs.append(self.create_subscription(
                msg_type, topic, lambda data, c=conn, t=topic: self.write(c, t, data), qos, raw=True))
            self.get_logger().info(f"recording {topic} [{ros_type}]")

    def write(self, conn, topic, data: bytes):
        self.writer.write(conn, time.time_ns(), data)
        self.counts[topic] += 1
        storage = self.writer.storage
        if len(storage.chunks) != self._chunks_flushed:  # a chunk just closed: put it on disk
            storage.bio.flush()
            self._chunks_flushed = len(storage.chunks)

    def close(self):
        self.writer.close()


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    ap = argparse.ArgumentParser(prog="impetus-record", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", default=None, help="bag directory (must not exist)")
    ap.add_argument("--topics", nargs="+", default=list(DEFAULT_TOPICS))
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many wall s")
    args = ap.parse_args(remove_ros_args(argv)[1:])
    out = Path(args.output or time.strftime("impetus_%Y_%m_%d-%H_%M_%S"))
    if out.exists():
        print(f"impetus-record: {out} exists; choose a new bag directory", file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    rec = Recorder(out, args.topics)
    end = time.monotonic() + args.duration if args.duration else None
    try:
        while rclpy.ok() and (end is None or time.monotonic() < end):
            rclpy.spin_once(rec, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rec.close()
        summary = ", ".join(f"{t}: {n}" for t, n in rec.counts.items()) or "no topics found"
        print(f"impetus-record: wrote {out} ({summary})")
        rec.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
