"""Poses that Foxglove clients publish for the kinematic colliders: the channels each client
advertised, the newest pose per collider waiting for the stepping thread, and the counts of
accepted and refused poses for /diagnostics.

The SDK calls ``advertised``, ``unadvertised`` and ``message`` on its own thread; the stepping
thread calls ``apply``, which gives each waiting pose to the runtime's KinematicInputs."""
from __future__ import annotations

import threading

from impetus_ros.runtime.inputs import KinematicInputs, pose_topic
from impetus_ros.runtime.pose_gate import PoseRefused

from . import schemas
from .pose_input import StampedPose, decode_pose_stamped


class ClientPoses:
    def __init__(self, inputs: KinematicInputs, frame_id: str, counts: dict):
        """``counts``: where poses_accepted and poses_rejected are counted (the view's counts)."""
        self.inputs, self.frame_id, self.counts = inputs, frame_id, counts
        # static colliders' topics too: a pose sent there is refused and counted, not dropped
        self.topics = {"/" + pose_topic(n): n for n in inputs.listened}  # topic: collider name
        self.last_rejection = ""
        self._lock = threading.Lock()
        self._pending: dict[str, StampedPose] = {}  # collider name: its newest pose
        self._channels: dict[tuple[int, int], tuple[str, str, str]] = {}

    # ---- the SDK's thread ---------------------------------------------------------------------
    def advertised(self, client_id: int, channel) -> None:
        with self._lock:
            self._channels[(client_id, channel.id)] = (channel.topic, channel.encoding,
                                                       channel.schema_name)

    def unadvertised(self, client_id: int, channel_id: int) -> None:
        with self._lock:
            self._channels.pop((client_id, channel_id), None)

    def message(self, client_id: int, channel_id: int, data: bytes) -> None:
        with self._lock:
            topic, encoding, schema = self._channels.get((client_id, channel_id), ("", "", ""))
        topic = "/" + topic.lstrip("/")
        name = self.topics.get(topic)
        if name is None:
            return  # a channel this server does not listen to
        if encoding != "cdr" or schema != schemas.POSE_STAMPED:
            self.rejected(f"{topic}: expected {schemas.POSE_STAMPED} in cdr, "
                          f"got {schema or '?'} in {encoding or '?'}")
            return
        try:
            pose = decode_pose_stamped(bytes(data))
        except ValueError as exc:
            self.rejected(f"{topic}: {exc}")
            return
        with self._lock:
            self._pending[name] = pose  # the newest wins: a collider follows the latest pose

    def rejected(self, why: str) -> None:
        with self._lock:
            self.counts["poses_rejected"] += 1
            self.last_rejection = why

    def counts_copy(self) -> dict:
        with self._lock:
            return dict(self.counts)

    # ---- the stepping thread ------------------------------------------------------------------
    def apply(self, sim_time: float) -> None:
        """Give each collider's waiting pose to the inputs (its gate, then the World)."""
        with self._lock:
            pending, self._pending = self._pending, {}
        for name, pose in pending.items():
            try:
                self.inputs.offer(name, pose.position, pose.orientation, pose.stamp,
                                  pose.frame_id, self.frame_id, sim_time)
            except PoseRefused as exc:
                self.rejected(f"/{pose_topic(name)} rejected: {exc}")
                continue
            with self._lock:
                self.counts["poses_accepted"] += 1
