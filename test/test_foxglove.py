"""impetus-foxglove: a WebSocket client speaking the Foxglove protocol (foxglove.sdk.v1) subscribes,
receives ROS 2 CDR messages and decodes them with rclpy; a client-published PoseStamped moves the
ball; the DiagnosticArray encoder writes rclpy's bytes; the command stops on SIGINT."""
import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from impetus_ros.foxglove.diagnostics import Status, diagnostic_array_writer
from test_cdr import assert_same_wire_bytes

pytest.importorskip("foxglove")
from websockets.sync.client import connect

REPO = Path(__file__).resolve().parents[1]
SCENE = str(REPO / "test" / "scenes" / "small_box.yaml")
SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30.3 speaks (it refuses foxglove.websocket.v1)


@pytest.mark.parametrize("frame_id, statuses", [
    ("", []),
    ("base", [Status("a", 0, "", "", {})]),
    ("world", [Status("impetus_ros: physics", 1, "behind: 3 steps", "cpu",
                      {"particles": 49, "dt": 0.0005, "device": "cpu", "x": ""}),
               Status("second", 2, "fault ü", "cuda:0", {"k" * 7: "v" * 5})]),
])
def test_diagnostic_array_bytes_equal_rclpy(frame_id, statuses):
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_000_000
    msg.header.frame_id = frame_id
    msg.status = [DiagnosticStatus(level=bytes([s.level]), name=s.name, message=s.message,
                                   hardware_id=s.hardware_id,
                                   values=[KeyValue(key=k, value=str(v)) for k, v in s.values.items()])
                  for s in statuses]
    w = diagnostic_array_writer((12, 345_000_000), statuses, frame_id)
    ref = bytes(serialize_message(msg))
    assert_same_wire_bytes(w, ref)
    back = deserialize_message(w.getvalue(), DiagnosticArray)
    assert [(s.name, s.level, s.message, [(kv.key, kv.value) for kv in s.values]) for s in back.status] \
        == [(s.name, bytes([s.level]), s.message, [(k, str(v)) for k, v in s.values.items()])
            for s in statuses]


class FoxgloveClient:
    """The client side of the Foxglove WebSocket protocol, as far as these tests need it."""

    def __init__(self, port: int):
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10)
        self.ws.__enter__()  # websockets' sync client: a connection used as its own context
        self.channels: dict[str, dict] = {}
        self.server_info: dict = {}
        self.subscriptions: dict[int, str] = {}

    def close(self):
        self.ws.__exit__(None, None, None)

    def handle_text(self, text):
        m = json.loads(text)
        if m["op"] == "serverInfo":
            self.server_info = m
        elif m["op"] == "advertise":
            self.channels.update({c["topic"]: c for c in m["channels"]})

    def wait_channels(self, topics, timeout=10.0):
        end = time.monotonic() + timeout
        while not set(topics) <= set(self.channels) and time.monotonic() < end:
            m = self.ws.recv(timeout=max(0.01, end - time.monotonic()))
            if isinstance(m, str):
                self.handle_text(m)
        assert set(topics) <= set(self.channels), sorted(self.channels)

    def subscribe(self, topic: str, sub_id: int):
        self.subscriptions[sub_id] = topic
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub_id, "channelId": self.channels[topic]["id"]}]}))

    def receive(self, topic: str, timeout=10.0) -> tuple[int, bytes]:
        """(log time ns, payload) of the next message on `topic`; the binary frame is
        opcode 0x01, subscription id (uint32 LE), log time (uint64 LE ns), payload."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.ws.recv(timeout=max(0.01, end - time.monotonic()))
            if isinstance(m, str):
                self.handle_text(m)
                continue
            assert m[0] == 0x01
            sub_id, log_time = struct.unpack_from("<IQ", m, 1)
            if self.subscriptions.get(sub_id) == topic:
                return log_time, m[13:]
        raise AssertionError(f"no message on {topic} within {timeout} s")

    def advertise(self, channel_id: int, topic: str, schema_name: str):
        self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": channel_id, "topic": topic, "encoding": "cdr", "schemaName": schema_name}]}))

    def publish(self, channel_id: int, payload: bytes):
        """Client message data: opcode 0x01, client channel id (uint32 LE), payload."""
        self.ws.send(struct.pack("<BI", 0x01, channel_id) + payload)


@pytest.fixture(scope="module")
def live():
    import warp as wp
    wp.config.log_level = wp.LOG_WARNING
    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    world = World.from_scene(SCENE, device="cpu")
    view = LiveView(world, port=0, publish_hz=30.0).start()
    yield view
    view.stop()


@pytest.fixture
def client(live):
    c = FoxgloveClient(live.port)
    c.wait_channels(["/particles/cloud", "/particles/poses", "/particles/markers", "/diagnostics"])
    yield c
    c.close()


def test_server_speaks_the_sdk_subprotocol_and_advertises_ros2_cdr_channels(live, client):
    assert client.ws.subprotocol == SUBPROTOCOL
    assert "clientPublish" in client.server_info["capabilities"]
    assert client.server_info["supportedEncodings"] == ["cdr"]
    for topic, schema in (("/particles/cloud", "sensor_msgs/msg/PointCloud2"),
                          ("/particles/poses", "geometry_msgs/msg/PoseArray"),
                          ("/particles/markers", "visualization_msgs/msg/MarkerArray"),
                          ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")):
        c = client.channels[topic]
        assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == ("cdr", schema, "ros2msg")
        assert "std_msgs/Header header" in c["schema"]  # the definition text, dependencies after


def test_subscribed_messages_decode_with_rclpy_and_match_the_world(live, client):
    client.subscribe("/particles/cloud", 1)
    client.subscribe("/particles/poses", 2)
    client.subscribe("/diagnostics", 3)
    log_time, raw = client.receive("/particles/cloud")
    cloud = deserialize_message(raw, PointCloud2)
    n = live.world.count
    assert (cloud.width, cloud.height, [f.name for f in cloud.fields]) == (
        n, 1, ["x", "y", "z", "speed", "radius"])
    pts = np.frombuffer(bytes(cloud.data), "<f4").reshape(n, 5)
    assert np.allclose(pts[:, 4], 0.015)  # small_box.yaml's radius
    stamp = cloud.header.stamp.sec * 10**9 + cloud.header.stamp.nanosec
    assert log_time == stamp and cloud.header.frame_id == "world"
    # the 49 spheres rest on the floor inside the box the scene puts them in
    assert np.all(np.abs(pts[:, :2]) < 0.2) and np.all(np.abs(pts[:, 2] - 0.015) < 0.02)
    _, raw = client.receive("/particles/poses")
    poses = deserialize_message(raw, PoseArray)
    assert len(poses.poses) == n
    _, raw = client.receive("/diagnostics")
    diag = deserialize_message(raw, DiagnosticArray)
    values = {kv.key: kv.value for kv in diag.status[0].values}
    assert values["particles"] == str(n) and values["device"] == "cpu"


BODY_SCENE = {
    "world": {"device": "cpu", "dt": 1e-3, "solver": "dem", "gravity": [0.0, 0.0, 0.0]},
    "particles": [{"block": {"lower": [0.2, 0.2, 0.0], "upper": [0.26, 0.26, 0.03],
                             "radius": 0.015, "spacing": 0.031}}],
    "bodies": [{"box": {"size": [0.1, 0.06, 0.04], "sphere_radius": 0.01},
                "position": [-0.1, 0.0, 0.1], "orientation": [0.0, 0.0, 0.3826834, 0.9238795]},
               {"cylinder": {"radius": 0.03, "length": 0.05, "sphere_radius": 0.01},
                "position": [0.05, -0.1, 0.1]},
               {"spheres": {"centers": [[0, 0, 0], [0.03, 0, 0]], "radii": [0.01, 0.01]},
                "position": [0.0, 0.1, 0.1]}],
    "planes": [{"normal": [0, 0, 1], "offset": 0.0}],
}


def test_a_scene_with_bodies_serves_their_poses_and_markers(client):
    """At rest without gravity the bodies keep their poses: bodies/poses (decoded with rclpy) has
    one pose per body, equal to World.body_state(); the markers have the "bodies" namespace, a
    CUBE, a CYLINDER and a SPHERE_LIST. A scene without bodies advertises no bodies/poses."""
    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    assert "/bodies/poses" not in client.channels
    world = World.from_scene(BODY_SCENE)
    state = world.body_state()
    with LiveView(world, port=0, publish_hz=30.0) as view:
        c = FoxgloveClient(view.port)
        try:
            c.wait_channels(["/bodies/poses", "/particles/markers"])
            ch = c.channels["/bodies/poses"]
            assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == (
                "cdr", "geometry_msgs/msg/PoseArray", "ros2msg")
            c.subscribe("/bodies/poses", 1)
            c.subscribe("/particles/markers", 2)
            log_time, raw = c.receive("/bodies/poses")
            poses = deserialize_message(raw, PoseArray)
            markers = deserialize_message(c.receive("/particles/markers")[1], MarkerArray)
        finally:
            c.close()
    assert len(poses.poses) == world.body_count == 3
    assert log_time == poses.header.stamp.sec * 10**9 + poses.header.stamp.nanosec
    got = np.array([[p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
                     p.orientation.z, p.orientation.w] for p in poses.poses])
    assert np.allclose(got[:, :3], state["position"], atol=1e-6)
    assert np.allclose(got[:, 3:], state["orientation"], atol=1e-6)
    bodies = [m for m in markers.markers if m.ns == "bodies"]
    assert [(m.id, m.type) for m in bodies] == [(0, 1), (1, 3), (2, 7)]  # CUBE CYLINDER SPHERE_LIST
    assert np.allclose([bodies[0].scale.x, bodies[0].scale.y, bodies[0].scale.z], [0.1, 0.06, 0.04])
    assert len(bodies[2].points) == 2


def test_a_scene_with_colliders_draws_them_in_the_markers():
    """colliders_small.yaml (a static plate, a kinematic paddle and the scoop mesh, and the
    control ball): the markers decoded with rclpy have the "colliders" namespace with a CUBE per
    box and the scoop's TRIANGLE_LIST, each at the World's collider pose, the mesh's points its
    triangles' corners in the collider frame, static grey and kinematic orange; the control ball
    keeps its own marker."""
    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    from impetus_ros.wire.collider_markers import KINEMATIC_COLOUR, STATIC_COLOUR
    world = World.from_scene(str(REPO / "test" / "scenes" / "colliders_small.yaml"), device="cpu")
    names = world.collider_names
    with LiveView(world, port=0, publish_hz=30.0) as view:
        c = FoxgloveClient(view.port)
        try:
            c.wait_channels(["/particles/markers"])
            c.subscribe("/particles/markers", 1)
            markers = deserialize_message(c.receive("/particles/markers")[1], MarkerArray)
        finally:
            c.close()
    shown = [m for m in markers.markers if m.ns == "colliders"]
    index = {n: names.index(n) for n in ("plate", "paddle", "scoop")}
    assert [(m.id, m.type) for m in shown] == [(3 * index["plate"], 1), (3 * index["paddle"], 1),
                                              (3 * index["scoop"], 11)]  # CUBE CUBE TRIANGLE_LIST
    assert [m.ns for m in markers.markers].count("control_sphere") == 1
    for m, name in zip(shown, ("plate", "paddle", "scoop")):
        x, q = world.collider_pose(name)  # neither moves: nothing drives them
        p = m.pose
        assert np.allclose([p.position.x, p.position.y, p.position.z], x, atol=1e-9)
        assert np.allclose([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w], q)
        colour = STATIC_COLOUR if name == "plate" else KINEMATIC_COLOUR
        assert np.allclose([m.color.r, m.color.g, m.color.b, m.color.a], colour, atol=1e-6)
    assert np.allclose([shown[0].scale.x, shown[0].scale.y, shown[0].scale.z], [0.4, 0.4, 0.02])
    spec = world.collider_specs[index["scoop"]]
    corners = np.array([[pt.x, pt.y, pt.z] for pt in shown[2].points])
    assert len(corners) == 3 * len(spec.triangles) > 0
    assert np.allclose(corners, spec.vertices[spec.triangles.reshape(-1)])


def test_a_client_published_pose_moves_a_kinematic_collider_and_turns_it():
    """colliders/paddle/pose from a client moves the paddle (not only the ball): its marker and the
    World's pose reach the published position and orientation; a pose in another frame is
    refused under the paddle's topic."""
    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    world = World.from_scene(str(REPO / "test" / "scenes" / "colliders_small.yaml"), device="cpu")
    paddle = 3 * world.collider_names.index("paddle")
    target, turn = (0.05, -0.04, 0.3), (0.0, 0.0, np.sin(0.2), np.cos(0.2))
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = target
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = turn
    with LiveView(world, port=0, publish_hz=30.0) as view:
        c = FoxgloveClient(view.port)
        try:
            c.wait_channels(["/particles/markers"])
            c.subscribe("/particles/markers", 1)
            c.advertise(21, "/colliders/paddle/pose", "geometry_msgs/msg/PoseStamped")
            end, shown = time.monotonic() + 10, None
            while time.monotonic() < end:
                c.publish(21, bytes(serialize_message(msg)))
                markers = deserialize_message(c.receive("/particles/markers")[1], MarkerArray)
                shown = [m for m in markers.markers if m.ns == "colliders" and m.id == paddle][0].pose
                if np.allclose([shown.position.x, shown.position.y, shown.position.z], target,
                               atol=1e-6):
                    break
            msg.header.frame_id = "map"
            c.publish(21, bytes(serialize_message(msg)))
            end = time.monotonic() + 5
            while "map" not in view.last_rejection and time.monotonic() < end:
                time.sleep(0.05)
        finally:
            c.close()
    assert np.allclose([shown.position.x, shown.position.y, shown.position.z], target, atol=1e-6)
    o = shown.orientation
    assert np.allclose([o.x, o.y, o.z, o.w], turn, atol=1e-6)
    x, q = world.collider_pose("paddle")
    assert np.allclose(x, target, atol=1e-6) and np.allclose(q, turn, atol=1e-6)
    assert view.counts["poses_accepted"] >= 1
    assert "/colliders/paddle/pose rejected: frame_id 'map'" in view.last_rejection


def test_simulation_runs_at_real_time(live, client):
    client.subscribe("/particles/poses", 4)
    seen = []  # (wall time received, log time): kept up with, so the queue delay stays the same
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        log_time, _ = client.receive("/particles/poses")
        seen.append((time.monotonic(), log_time))
    (w0, t0), (w1, t1) = seen[len(seen) // 4], seen[-1]
    rate = (t1 - t0) * 1e-9 / (w1 - w0)
    assert 0.8 < rate < 1.2, rate  # simulated seconds per wall second
    assert len(seen) > 20  # ~30 Hz


def test_a_client_published_pose_moves_the_control_ball(live, client):
    client.subscribe("/particles/markers", 5)
    client.advertise(9, "/control_sphere/pose", "geometry_msgs/msg/PoseStamped")
    target = (0.05, -0.04, 0.3)
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = target
    msg.pose.orientation.w = 1.0
    end = time.monotonic() + 10
    ball = None
    while time.monotonic() < end:
        client.publish(9, bytes(serialize_message(msg)))
        markers = deserialize_message(client.receive("/particles/markers")[1], MarkerArray)
        ball = [m for m in markers.markers if m.ns == "control_sphere"][0].pose.position
        if np.allclose([ball.x, ball.y, ball.z], target, atol=1e-6):
            break
    assert np.allclose([ball.x, ball.y, ball.z], target, atol=1e-6)
    assert live.counts["poses_accepted"] >= 1


def test_a_pose_in_another_frame_is_refused_and_counted(live, client):
    client.advertise(11, "/control_sphere/pose", "geometry_msgs/msg/PoseStamped")
    msg = PoseStamped()
    msg.header.frame_id = "map"
    msg.pose.position.z = 0.4
    before = live.counts["poses_rejected"]
    end = time.monotonic() + 5
    while live.counts["poses_rejected"] == before and time.monotonic() < end:
        client.publish(11, bytes(serialize_message(msg)))
        time.sleep(0.05)
    assert live.counts["poses_rejected"] > before
    assert "frame_id 'map'" in live.last_rejection
    client.advertise(12, "/control_sphere/pose", "geometry_msgs/msg/Twist")
    client.publish(12, b"\x00\x01\x00\x00" + bytes(48))
    end = time.monotonic() + 5
    while "Twist" not in live.last_rejection and time.monotonic() < end:
        time.sleep(0.05)
    assert "expected geometry_msgs/msg/PoseStamped" in live.last_rejection


def test_impetus_foxglove_serves_and_stops_on_sigint(tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "impetus_ros.foxglove.cli", "--scene", SCENE,
                             "--port", "0", "--device", "cpu"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)
    try:
        line = ""
        while proc.poll() is None and "serving" not in line:
            line = proc.stdout.readline()
        assert "serving ws://127.0.0.1:" in line, (line, proc.stderr.read() if proc.poll() else "")
        port = int(line.split("ws://127.0.0.1:")[1].split()[0])
        c = FoxgloveClient(port)
        c.wait_channels(["/particles/poses"])
        c.subscribe("/particles/poses", 1)
        assert len(deserialize_message(c.receive("/particles/poses")[1], PoseArray).poses) == 49
        c.close()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped at" in out and "Traceback" not in err


def test_the_foxglove_extra_pins_the_sdk_these_tests_ran():
    import re
    from importlib.metadata import version
    pins = re.findall(r'"foxglove-sdk==([0-9.]+)"', (REPO / "setup.py").read_text())
    assert pins == [version("foxglove-sdk")]


def test_a_scene_with_sensors_serves_their_images_and_geometry():
    """sensors_small.yaml's camera and height map: their channels are advertised with their ROS
    types, and what arrives decodes with rclpy to the images the World renders."""
    from sensor_msgs.msg import CameraInfo, Image

    from impetus_ros.foxglove.live import LiveView
    from impetus_ros.physics import World
    from impetus_ros.wire.image import decode_32fc1
    world = World.from_scene(str(REPO / "test" / "scenes" / "sensors_small.yaml"))
    with LiveView(world, port=0, publish_hz=30.0) as view:
        c = FoxgloveClient(view.port)
        try:
            topics = ["/sensors/eye/depth", "/sensors/eye/camera_info", "/sensors/eye/pose",
                      "/sensors/eye/points", "/sensors/bed/height", "/sensors/bed/info"]
            c.wait_channels(topics)
            assert c.channels["/sensors/eye/depth"]["schemaName"] == "sensor_msgs/msg/Image"
            assert c.channels["/sensors/bed/info"]["schemaName"] == "nav_msgs/msg/MapMetaData"
            assert c.channels["/sensors/eye/points"]["schemaName"] == "sensor_msgs/msg/PointCloud2"
            c.subscribe("/sensors/eye/depth", 1)
            c.subscribe("/sensors/eye/camera_info", 2)
            c.subscribe("/sensors/bed/height", 3)
            c.subscribe("/sensors/eye/points", 4)
            log_time, raw = c.receive("/sensors/eye/depth", timeout=20)
            depth = deserialize_message(raw, Image)
            info = deserialize_message(c.receive("/sensors/eye/camera_info", timeout=20)[1], CameraInfo)
            height = decode_32fc1(deserialize_message(c.receive("/sensors/bed/height", timeout=20)[1], Image))
            points = deserialize_message(c.receive("/sensors/eye/points", timeout=20)[1], PointCloud2)
        finally:
            c.close()
    assert log_time == depth.header.stamp.sec * 10**9 + depth.header.stamp.nanosec
    img = decode_32fc1(depth)
    assert img.shape == (24, 32) and depth.header.frame_id == "eye_optical" and np.isfinite(img).all()
    assert (info.width, info.height) == (32, 24)
    assert height.shape == (30, 30) and 0.0 <= height.min()
    assert (points.height, points.width, points.header.frame_id) == (24, 32, "eye_optical")
    z = np.frombuffer(bytes(points.data), "<f4").reshape(24, 32, 3)[..., 2]
    assert np.isfinite(z).all() and 0.0 < z.min()
