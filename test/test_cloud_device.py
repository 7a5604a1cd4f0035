"""The device encoder (Warp kernels writing PointCloud2 / PoseArray rows into host buffers) gives
the numpy encoders' bytes for the world's state, and rclpy reads them. Run on the CPU device here;
the same kernels run on CUDA (IMPETUS_TEST_DEVICE=cuda:0)."""
import os

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2

from impetus_ros.physics import World
from impetus_ros.wire import cloud, kernels
from impetus_ros.wire.device_encoder import DeviceEncoder, cloud_layout, marker_points, pose_layout
from impetus_ros.wire.markers import speed_colors
from impetus_ros.wire.pose_array import pose_array

DEVICE = os.environ.get("IMPETUS_TEST_DEVICE", "cpu")


def moving_world(precision="float32", count=300):
    rng = np.random.default_rng(1)
    return World.from_scene({
        "world": {"dt": 1e-4, "device": DEVICE, "precision": precision, "gravity": [0, 0, -9.81]},
        "particles": [{"random": {"count": count, "lower": [-0.3, -0.3, 0.0], "upper": [0.3, 0.3, 0.5],
                                  "radius": float(rng.uniform(0.005, 0.01))}}],
        "planes": [{"normal": [0, 0, 1], "offset": 0.0}],
    })


def wait(slot):
    while not slot.ready:
        pass
    return bytes(slot.view)


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_device_cloud_equals_numpy_cloud(precision):
    world = moving_world(precision)
    world.step(20)
    enc = DeviceEncoder(cloud_layout(), world.device)
    slot = enc.encode((7, 5), "world", world.device_arrays(), world.count)
    ours = wait(slot)
    x, v = world.positions(), world.velocities()
    ref = cloud.point_cloud2((7, 5), "world", x, np.linalg.norm(v.astype(np.float64), axis=1))
    assert len(ours) == len(ref)
    head = cloud.prefix((7, 5), "world", world.count, False).length
    assert ours[:head] == ref[:head] and ours[-1:] == ref[-1:]
    a = np.frombuffer(ours[head:-1], "<f4").reshape(-1, 4)
    b = np.frombuffer(ref[head:-1], "<f4").reshape(-1, 4)
    np.testing.assert_array_equal(a[:, :3], b[:, :3])  # positions: the same float32 rounding
    np.testing.assert_allclose(a[:, 3], b[:, 3], rtol=2e-7, atol=1e-12)  # speed: sqrt in float32
    assert np.all(b[:, 3] > 0)  # the particles fall: the speeds are worth comparing
    msg = deserialize_message(ours, PointCloud2)
    assert msg.width == world.count and msg.is_dense and msg.header.frame_id == "world"


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("frame_id", ["", "w", "world", "map_frame"])
def test_device_poses_equal_numpy_poses(precision, frame_id):
    world = moving_world(precision, count=50)
    world.step(5)
    enc = DeviceEncoder(pose_layout(), world.device)
    ours = wait(enc.encode((3, 999), frame_id, world.device_arrays(), world.count))
    ref = pose_array((3, 999), frame_id, world.positions(), world.orientations())
    assert ours == ref  # exact: float -> double is exact, padding is zero in both
    back = deserialize_message(ours, PoseArray)
    assert len(back.poses) == world.count and back.header.frame_id == frame_id


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("chunk", [kernels.CPU_CHUNK, 1, 7])  # 1: the rows a CUDA thread writes
def test_rows_across_thread_chunks(precision, chunk, monkeypatch):
    """More rows than one thread writes, the last chunk partial: every row is written once."""
    import warp as wp
    monkeypatch.setattr(kernels, "rows_chunk", lambda device: chunk)
    n = 2 * kernels.CPU_CHUNK + 7
    rng = np.random.default_rng(3)
    vec, quat = (wp.vec3f, wp.quatf) if precision == "float32" else (wp.vec3d, wp.quatd)
    x, v = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = rng.uniform(0.01, 0.02, n)
    scalar = wp.float32 if precision == "float32" else wp.float64
    arrays = {"position": wp.array(x, dtype=vec, device=DEVICE), "velocity": wp.array(v, dtype=vec, device=DEVICE),
              "orientation": wp.array(q, dtype=quat, device=DEVICE), "radius": wp.array(r, dtype=scalar, device=DEVICE)}
    xs, vs, qs, rs = (arrays[k].numpy() for k in ("position", "velocity", "orientation", "radius"))
    ours = wait(DeviceEncoder(cloud_layout(with_radius=True), DEVICE).encode((1, 1), "w", arrays, n))
    _, _, cols = cloud.decode(ours)
    for k, c in enumerate("xyz"):
        np.testing.assert_array_equal(cols[c], xs[:, k].astype(np.float32))
    np.testing.assert_allclose(cols["speed"], np.linalg.norm(vs.astype(np.float64), axis=1), rtol=3e-7)
    np.testing.assert_array_equal(cols["radius"], rs.astype(np.float32))
    poses = wait(DeviceEncoder(pose_layout(), DEVICE).encode((1, 1), "w", arrays, n))
    assert poses == pose_array((1, 1), "w", xs, qs)


def test_two_slots_then_skip_until_released():
    world = moving_world(count=10)
    enc = DeviceEncoder(cloud_layout(with_radius=True), world.device)
    a = enc.encode((0, 0), "world", world.device_arrays(), world.count)
    b = enc.encode((0, 1), "world", world.device_arrays(), world.count)
    assert a is not b and enc.encode((0, 2), "world", world.device_arrays(), world.count) is None
    assert enc.skipped == 1
    first = wait(a)
    a.release()
    world.step(30)
    c = enc.encode((0, 3), "world", world.device_arrays(), world.count)
    assert c is a and wait(b) != wait(c)  # a reused slot holds the new state
    _, _, cols = cloud.decode(wait(c))
    np.testing.assert_array_equal(cols["radius"], world.radius.astype(np.float32))
    np.testing.assert_array_equal(cols["z"], world.positions()[:, 2].astype(np.float32))
    assert cloud.decode(first)[2]["z"].tolist() != cols["z"].tolist()


def test_empty_world_and_growing_frame_id():
    enc = DeviceEncoder(pose_layout(), DEVICE)
    ours = wait(enc.encode((1, 2), "world", {}, 0))  # no rows: the arrays are not read
    assert ours == pose_array((1, 2), "world", np.zeros((0, 3)), np.zeros((0, 4)))
    world = moving_world(count=5)
    enc = DeviceEncoder(pose_layout(), world.device)
    for frame in ("a", "a" * 100):  # a longer prefix moves the rows within the same slot
        slot = enc.encode((1, 2), frame, world.device_arrays(), world.count)
        assert wait(slot) == pose_array((1, 2), frame, world.positions(), world.orientations())
        slot.release()


def test_marker_points_strided_with_speed_colours():
    world = moving_world(count=101)
    world.step(40)
    points, colors = marker_points(world.device_arrays(), world.count, 10, 1.0, world.device)
    assert points.shape == (11, 3) and colors.shape == (11, 4)
    np.testing.assert_array_equal(points, world.positions()[::10].astype(np.float64))
    ref = speed_colors(np.linalg.norm(world.velocities()[::10], axis=1))
    np.testing.assert_allclose(colors, ref, atol=1e-6)
