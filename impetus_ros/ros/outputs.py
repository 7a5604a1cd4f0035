"""sim_node's publishing side: particles/poses, particles/cloud (encoded on the simulation's
device), particles/markers (the particles' SPHERE_LIST and the rigid bodies, one stride keeping all their
spheres within max_markers, encoded on the host),
and bodies/poses (the rigid bodies' centre-of-mass poses, when the scene has bodies).

The big messages take three steps, none of which waits for the physics:
1. ``publish`` (publish timer): a Warp kernel writes the message rows from the world's device
   arrays into a free slot of that topic's double buffer (device_encoder.py); on CUDA an
   asynchronous copy brings them into pinned host memory while the next steps run.
2. ``poll`` (every step tick and publish tick): slots whose bytes are complete go to the hand-off
   thread (handoff.py), which publishes them without holding the GIL.
3. The hand-off thread releases the slot once Fast DDS has the message.
A topic nobody subscribes to costs nothing; a topic whose two slots are both still on their way
skips that message (counted in ``skipped``).

Another published PoseArray or cloud is one ``add_stream`` call with a source of device arrays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from geometry_msgs.msg import PoseArray, WrenchStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from impetus_ros.runtime.marker_budget import drawn_count, marker_stride, sphere_lists
from impetus_ros.runtime.scene_markers import SPEED_COLOUR_MAX, marker_diameter, scene_shapes
from impetus_ros.wire.device_encoder import (DeviceEncoder, Layout, Slot, cloud_layout,
                                             marker_points, pose_layout)
from impetus_ros.wire.markers import marker_array

from .handoff import HandOff

# Above this many spheres to draw (particles and bodies' together) markers are off unless asked
# for: RViz draws tens of thousands slowly; particles/cloud (PointCloud2) carries every particle
# for viewers and stacks.
MARKERS_DEFAULT_MAX_PARTICLES = 20_000
RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}


def big_topic_qos(reliability: str) -> QoSProfile:
    """reliable: keep the last 2 (a slow subscriber gets the newest, not a queue); best_effort:
    the sensor-data convention (depth 5)."""
    if reliability not in RELIABILITY:
        raise ValueError(f"qos_reliability: {reliability!r} is not one of {', '.join(RELIABILITY)}")
    depth = 2 if reliability == "reliable" else 5
    return QoSProfile(depth=depth, reliability=RELIABILITY[reliability], history=HistoryPolicy.KEEP_LAST)


@dataclass
class Stream:
    """One device-encoded topic."""
    key: str
    publisher: object
    encoder: DeviceEncoder
    source: Callable[[], tuple[dict, int]]  # -> (device arrays, count), read at publish time
    pending: list[Slot] = field(default_factory=list)  # encoding / copying, in order
    encode_seconds: float = 0.0  # main-thread time of the last encode


class Outputs:
    def __init__(self, node, world, reliability: str = "reliable", cloud_radius: bool = False,
                 use_rcl: bool = True):
        self.node, self.world = node, world
        self.qos = big_topic_qos(reliability)
        self.handoff = HandOff(self._handoff_error, use_rcl=use_rcl)
        self.published = {"poses": 0, "cloud": 0, "markers": 0}  # messages handed to Fast DDS
        self.streams: dict[str, Stream] = {}
        self.add_stream("poses", PoseArray, "particles/poses", pose_layout(), self._particles)
        self.add_stream("cloud", PointCloud2, "particles/cloud", cloud_layout(cloud_radius),
                        self._particles)
        if world.body_count:  # centre-of-mass poses of the rigid bodies, x y z w in frame_id
            self.add_stream("bodies", PoseArray, "bodies/poses", pose_layout(), self._bodies)
        self.pub_markers = node.create_publisher(MarkerArray, "particles/markers", self.qos)
        self.marker_diameter = marker_diameter(world.radius)  # fixed per scene
        self.sphere_lists = sphere_lists(world)  # spheres in each SPHERE_LIST, fixed per scene
        self.marker_stride = 1
        self._error_logged = False
        # colliders/<name>/wrench: what the grains push each collider with, averaged over the
        # publish interval (force in frame_id, torque about the collider's origin)
        self.pub_wrench = {n: node.create_publisher(WrenchStamped, f"colliders/{n}/wrench", 10)
                           for n in world.collider_names}

    def add_stream(self, key: str, msg_type, topic: str, layout: Layout,
                   source: Callable[[], tuple[dict, int]]):
        pub = self.node.create_publisher(msg_type, topic, self.qos)
        self.streams[key] = Stream(key, pub, DeviceEncoder(layout, self.world.device), source)
        self.published.setdefault(key, 0)

    def _particles(self):
        world = self.world
        return (world.device_arrays() if world.count else {}), world.count

    def _bodies(self):
        return self.world.body_device_arrays(), self.world.body_count

    @property
    def publishers(self) -> dict:
        return {**{k: s.publisher for k, s in self.streams.items()}, "markers": self.pub_markers}

    @property
    def skipped(self) -> dict[str, int]:
        return {k: s.encoder.skipped for k, s in self.streams.items()}

    # ---- publishing ---------------------------------------------------------------------------
    def publish(self, stamp: tuple[int, int], frame_id: str, enabled: dict[str, bool],
                max_markers: int):
        """Start one message on each enabled topic that has a subscriber."""
        self.poll()
        for key, s in self.streams.items():
            if not enabled.get(key, True) or s.publisher.get_subscription_count() == 0:
                continue
            t0 = time.perf_counter()
            arrays, n = s.source()
            slot = s.encoder.encode(stamp, frame_id, arrays, n)
            if slot is not None:
                s.pending.append(slot)
            s.encode_seconds = time.perf_counter() - t0
        self.poll()
        self._wrenches(stamp, frame_id)
        if enabled.get("markers", True) and self.pub_markers.get_subscription_count() > 0:
            self.pub_markers.publish(self._markers(stamp, frame_id, max_markers))
            self.published["markers"] += 1

    def _wrenches(self, stamp, frame_id: str):
        for name, pub in self.pub_wrench.items():
            if pub.get_subscription_count() == 0:
                continue  # the average then covers the time since someone last listened
            force, torque = self.world.collider_wrench(name)
            msg = WrenchStamped()
            msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
            msg.header.frame_id = frame_id
            (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) = (float(v) for v in force)
            (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = (float(v) for v in torque)
            pub.publish(msg)
            self.published[f"wrench/{name}"] = self.published.get(f"wrench/{name}", 0) + 1

    def poll(self):
        """Hand every slot whose bytes are complete to the publishing thread, in order."""
        for s in self.streams.values():
            while s.pending and s.pending[0].ready:
                slot = s.pending.pop(0)
                self.handoff.submit(s.key, s.publisher, slot.view, self._done(s.key, slot))

    def _done(self, key: str, slot: Slot):
        def done():  # on the hand-off thread, the only writer of these counts
            slot.release()
            self.published[key] += 1
        return done

    def _markers(self, stamp, frame_id: str, max_markers: int) -> bytes:
        world = self.world
        self.marker_stride = marker_stride(self.sphere_lists, max_markers)
        if world.count:
            points, colors = marker_points(world.device_arrays(), world.count, self.marker_stride,
                                           SPEED_COLOUR_MAX, world.device)
        else:
            points, colors = np.zeros((0, 3)), np.zeros((0, 4), np.float32)
        return marker_array(stamp, frame_id, points, self.marker_diameter, colors,
                            scene_shapes(world, stride=self.marker_stride))

    def diagnostics(self) -> dict:
        """For /diagnostics: how the big messages go out and what each last cost."""
        out = {"publish_path": "rcl zero-copy thread" if self.handoff.zero_copy else "publish(bytes) thread",
               "marker_stride": self.marker_stride,
               "marker_spheres": drawn_count(self.sphere_lists, self.marker_stride)}
        for k, s in self.streams.items():
            out[f"{k}_encode_ms"] = f"{1e3 * s.encode_seconds:.3f}"
            out[f"{k}_handoff_ms"] = f"{1e3 * self.handoff.seconds.get(k, 0.0):.3f}"
            out[f"{k}_skipped"] = s.encoder.skipped
        return out

    def _handoff_error(self, text: str):
        if not self._error_logged:  # once: a context shutting down fails every later message
            self._error_logged = True
            self.node.get_logger().warn(f"publishing failed: {text}")

    def flush(self, timeout: float = 5.0) -> bool:
        """Until every started message is published (tests, benchmarks, shutdown)."""
        end = time.monotonic() + timeout
        while any(s.pending for s in self.streams.values()) and time.monotonic() < end:
            self.poll()
            time.sleep(0.0005)
        return self.handoff.wait(max(0.0, end - time.monotonic()))

    def close(self):
        """Stop the hand-off thread: call before the publishers are destroyed."""
        self.handoff.close()
