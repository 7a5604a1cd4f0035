"""LiveView: a World stepped at real time on a thread, served on a Foxglove WebSocket.

Channels (message encoding cdr, ros2msg schemas, stamps and log times in simulation time):
/particles/cloud (PointCloud2: x y z speed radius), /particles/poses (PoseArray),
/particles/markers (MarkerArray: SPHERE_LIST by speed, the rigid bodies and colliders as sim_node
draws them, the ball, the planes), /bodies/poses (PoseArray: each rigid body's centre-of-mass pose; only for a
scene with bodies), /diagnostics (DiagnosticArray, 1 Hz). A client may advertise /control_sphere/pose (geometry_msgs/PoseStamped,
cdr) and publish on it: the poses move the control ball under the node's rules (BallInput: frame,
coordinate range, implied speed, a hold after 0.5 s without a pose).
"""
from __future__ import annotations

import threading
import time

import numpy as np
from foxglove.websocket import ServerListener

from impetus_ros.physics import limits
from impetus_ros.ros.ball_input import BallInput, PoseRefused
from impetus_ros.runtime.scene_markers import SPEED_COLOUR_MAX, marker_diameter, scene_shapes
from impetus_ros.wire.cloud import point_cloud2
from impetus_ros.wire.markers import marker_array, speed_colors
from impetus_ros.wire.pose_array import pose_array
from impetus_ros.wire.stamp import split_stamp

from . import schemas
from .diagnostics import ERROR, OK, WARN, Status, diagnostic_array
from .pose_input import decode_pose_stamped

CONTROL_TOPIC = "/control_sphere/pose"
WALL_BUDGET = 0.25  # s of stepping per tick at most, as sim_node: a slow scene falls behind


def stamp_ns(t: float) -> int:
    return int(round(t * 1e9))


class LiveView:
    """`start()` opens the server and the stepping thread; `stop()` ends both (idempotent)."""

    def __init__(self, world, host: str = "127.0.0.1", port: int = 8765, publish_hz: float = 30.0,
                 frame_id: str = "world", name: str = "impetus_ros"):
        if not 0.1 <= publish_hz <= 1000:
            raise ValueError(f"publish_hz: must be within 0.1 .. 1000, got {publish_hz:g}")
        self.world, self.host, self.port, self.name = world, host, port, name
        self.publish_period = 1.0 / publish_hz
        self.frame_id = frame_id
        self.ball = BallInput(world.time)
        self.radius = world.state()["radius"].astype(np.float32)
        self.marker_diameter = marker_diameter(self.radius)
        self.server = None
        self.fault: str | None = None
        self.counts = {"steps": 0, "skipped": 0, "published": 0, "poses_accepted": 0,
                       "poses_rejected": 0}
        self.last_rejection = ""
        self._lock = threading.Lock()
        self._pending_pose: tuple | None = None
        self._client_channels: dict[tuple[int, int], tuple[str, str, str]] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- server -------------------------------------------------------------------------------
    def start(self) -> "LiveView":
        import foxglove
        from foxglove.websocket import Capability

        self.context = foxglove.Context()

        def channel(topic, msgtype):
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=schemas.ros2msg(msgtype))
            return foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                    context=self.context)

        self.channels = {
            "cloud": channel("/particles/cloud", schemas.POINT_CLOUD2),
            "poses": channel("/particles/poses", schemas.POSE_ARRAY),
            "markers": channel("/particles/markers", schemas.MARKER_ARRAY),
            "diagnostics": channel("/diagnostics", schemas.DIAGNOSTIC_ARRAY),
        }
        if self.world.body_count:
            self.channels["bodies"] = channel("/bodies/poses", schemas.POSE_ARRAY)
        self.server = foxglove.start_server(
            name=self.name, host=self.host, port=self.port, context=self.context,
            capabilities=[Capability.ClientPublish], supported_encodings=["cdr"],
            server_listener=_Listener(self))
        self.port = self.server.port
        self._thread = threading.Thread(target=self._run, name="impetus-foxglove-sim", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=10)
        if self.server is not None:
            self.server.stop()
            self.server = None

    def stopped(self, timeout: float) -> bool:
        """Wait up to `timeout` s; whether the view has been stopped."""
        return self._stop.wait(timeout)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # ---- client poses (called on the SDK's thread) ----------------------------------------------
    def client_advertised(self, client_id: int, channel) -> None:
        with self._lock:
            self._client_channels[(client_id, channel.id)] = (
                channel.topic, channel.encoding, channel.schema_name)

    def client_unadvertised(self, client_id: int, channel_id: int) -> None:
        with self._lock:
            self._client_channels.pop((client_id, channel_id), None)

    def client_message(self, client_id: int, channel_id: int, data: bytes) -> None:
        with self._lock:
            topic, encoding, schema = self._client_channels.get((client_id, channel_id),
                                                                ("", "", ""))
        if topic.lstrip("/") != CONTROL_TOPIC.lstrip("/"):
            return  # a channel this server does not listen to
        if encoding != "cdr" or schema != schemas.POSE_STAMPED:
            self._rejected(f"{CONTROL_TOPIC}: expected {schemas.POSE_STAMPED} in cdr, "
                           f"got {schema or '?'} in {encoding or '?'}")
            return
        try:
            pose = decode_pose_stamped(bytes(data))
        except ValueError as exc:
            self._rejected(f"{CONTROL_TOPIC}: {exc}")
            return
        with self._lock:
            self._pending_pose = pose  # the newest wins: the ball follows the latest pose

    def _rejected(self, why: str) -> None:
        with self._lock:
            self.counts["poses_rejected"] += 1
            self.last_rejection = why

    def _apply_pose(self) -> None:
        with self._lock:
            pose, self._pending_pose = self._pending_pose, None
        if pose is None:
            return
        stamp, frame_id, p = pose
        w = self.world
        try:
            if not w.has_control_sphere:
                raise PoseRefused("scene", "this scene has no control_sphere")
            velocity = self.ball.check(p, stamp, frame_id, self.frame_id, w.ball_position, w.time)
            try:
                w.set_control_sphere(p, velocity)
            except ValueError as exc:
                raise PoseRefused("world", str(exc)) from None
        except PoseRefused as exc:
            self._rejected(f"{CONTROL_TOPIC} rejected: {exc}")
            return
        self.ball.accepted(p, stamp, bool(np.any(velocity)), w.time)
        with self._lock:
            self.counts["poses_accepted"] += 1

    # ---- stepping thread ----------------------------------------------------------------------
    def _run(self) -> None:
        w = self.world
        wall0, sim0 = time.monotonic(), w.time
        step_seconds = 1e-4  # measured as it goes
        next_publish, next_diag = 0.0, 0.0
        rtf_window = (wall0, w.time)
        self.rtf = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            self._apply_pose()
            if self.fault is None:
                due = int(((now - wall0) - (w.time - sim0)) / w.dt)
                fit = max(1, int(WALL_BUDGET / max(step_seconds, 1e-7)))
                n = min(due, fit)
                if due > n:  # behind real time: those steps are skipped, not owed
                    self.counts["skipped"] += due - n
                    wall0 += (due - n) * w.dt
                if n > 0:
                    self._step(n)
                    step_seconds = (time.monotonic() - now) / n
            if now >= next_publish:
                self.publish()
                next_publish = now + self.publish_period
            if now >= next_diag:
                wall = now - rtf_window[0]
                if wall > 0:
                    self.rtf = (w.time - rtf_window[1]) / wall
                rtf_window = (now, w.time)
                self.publish_diagnostics()
                next_diag = now + 1.0
            self._stop.wait(min(0.01, max(0.0, next_publish - time.monotonic())))

    def _step(self, n: int) -> None:
        w = self.world
        try:
            while n > 0:
                if self.ball.hold_due(w.time):
                    p = np.clip(w.ball_position, limits.COORDINATE.lo, limits.COORDINATE.hi)
                    w.set_control_sphere(p, np.zeros(3))
                    self.ball.held()
                until_hold = self.ball.steps_before_hold(w.time, w.dt)
                k = min(n, until_hold) if until_hold else n
                w.step(k)
                n -= k
                self.counts["steps"] += k
        except Exception as exc:  # a fault: stop stepping, keep serving, say so on /diagnostics
            self.fault = f"{type(exc).__name__}: {exc}"

    # ---- publishing ---------------------------------------------------------------------------
    def publish(self) -> None:
        w = self.world
        stamp = split_stamp(w.time)
        log_time = stamp_ns(w.time)
        x = w.positions()
        ch = self.channels
        if ch["cloud"].has_sinks() or ch["markers"].has_sinks():
            speed = np.linalg.norm(w.velocities(), axis=1).astype(np.float32)
        if ch["cloud"].has_sinks():
            ch["cloud"].log(point_cloud2(stamp, self.frame_id, x, speed, self.radius),
                            log_time=log_time)
        if ch["poses"].has_sinks():
            q = w.state()["orientation"]
            ch["poses"].log(pose_array(stamp, self.frame_id, x, q), log_time=log_time)
        bodies = ch.get("bodies")
        body_state = w.body_state() if w.body_count and (
            ch["markers"].has_sinks() or bodies.has_sinks()) else None
        if bodies is not None and bodies.has_sinks():
            bodies.log(pose_array(stamp, self.frame_id, body_state["position"],
                                      body_state["orientation"]), log_time=log_time)
        if ch["markers"].has_sinks():
            ch["markers"].log(marker_array(stamp, self.frame_id, x, self.marker_diameter,
                                           speed_colors(speed, SPEED_COLOUR_MAX),
                                           scene_shapes(w, body_state)), log_time=log_time)
        self.counts["published"] += 1

    def status(self) -> Status:
        w = self.world
        st = w.stats()
        level, message = OK, "running"
        if self.fault:
            level, message = ERROR, self.fault
        elif self.counts["skipped"]:
            level, message = WARN, (f"behind real time: {self.counts['skipped']} steps skipped; "
                                    f"real-time factor {self.rtf:.3g}")
        with self._lock:
            counts = dict(self.counts)
            rejection = self.last_rejection
        values = {"particles": st["particles"], "device": w.device,
                  "real_time_factor": f"{self.rtf:.3f}", "sim_time": f"{w.time:.4f}",
                  "dt": w.dt, "steps_done": counts["steps"], "steps_skipped": counts["skipped"],
                  "kinetic_energy": f"{st['kinetic_energy']:.6g}",
                  "poses_accepted": counts["poses_accepted"],
                  "poses_rejected": counts["poses_rejected"], "last_rejection": rejection}
        return Status("impetus_ros: physics (foxglove)", level, message, w.device, values)

    def publish_diagnostics(self) -> None:
        t = self.world.time
        self.channels["diagnostics"].log(diagnostic_array(split_stamp(t), [self.status()]),
                                         log_time=stamp_ns(t))


class _Listener(ServerListener):
    """foxglove ServerListener: client channels and their messages go to the LiveView."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_client_advertise(self, client, channel) -> None:
        self.view.client_advertised(client.id, channel)

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self.view.client_unadvertised(client.id, client_channel_id)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self.view.client_message(client.id, client_channel_id, data)


def wait_forever(view: LiveView) -> None:
    """Until Ctrl-C (KeyboardInterrupt in the main thread), then stop cleanly."""
    try:
        while not view.stopped(0.2):
            pass
    finally:
        view.stop()

