"""The PointCloud2 encoder (impetus_ros.wire.cloud) against rclpy's serializer and deserializer."""
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

from impetus_ros.wire import cloud


def reference(stamp, frame_id, x, speed, radius):
    """The message built the usual way: rclpy message objects."""
    names = ["x", "y", "z", "speed"] + (["radius"] if radius is not None else [])
    msg = PointCloud2()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = 1, len(x)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate(names)]
    msg.is_bigendian = False
    msg.point_step = 4 * len(names)
    msg.row_step = msg.point_step * len(x)
    cols = [x[:, 0], x[:, 1], x[:, 2], speed] + ([radius] if radius is not None else [])
    msg.data = np.stack(cols, axis=1).astype("<f4").tobytes()
    msg.is_dense = True
    return msg


def padding_mask(stamp, frame_id, n, with_radius):
    """Alignment padding of the message: the only bytes where rclpy may hold stale values."""
    w = cloud.prefix(stamp, frame_id, n, with_radius)
    mask = np.zeros(w.length + n * cloud.point_step(with_radius) + 1, bool)
    for off, k in w.padding:
        mask[off:off + k] = True
    return mask


@pytest.mark.parametrize("n", [0, 1, 3, 1000])
@pytest.mark.parametrize("frame_id", ["", "w", "world", "odom_frame", "a" * 37])
@pytest.mark.parametrize("with_radius", [False, True])
def test_point_cloud2_equals_rclpy_in_every_data_byte(n, frame_id, with_radius):
    rng = np.random.default_rng(n)
    x = rng.normal(size=(n, 3))
    speed = np.abs(rng.normal(size=n))
    radius = rng.uniform(0.01, 0.02, n) if with_radius else None
    stamp = (12, 345_678_901)
    ours = cloud.point_cloud2(stamp, frame_id, x, speed, radius)
    ref = serialize_message(reference(stamp, frame_id, x, speed, radius))
    assert len(ours) == len(ref)
    a, b = np.frombuffer(ours, np.uint8), np.frombuffer(ref, np.uint8)
    pad = padding_mask(stamp, frame_id, n, with_radius)
    diff = np.nonzero(a != b)[0]
    assert pad[diff].all(), f"data bytes differ at {diff[~pad[diff]][:10].tolist()}"
    assert not a[pad].any()

    back = deserialize_message(ours, PointCloud2)
    assert (back.height, back.width, back.is_dense, back.is_bigendian) == (1, n, True, False)
    assert back.point_step == (20 if with_radius else 16) and back.row_step == back.point_step * n
    assert [f.name for f in back.fields][:4] == ["x", "y", "z", "speed"]
    got = np.frombuffer(bytes(back.data), "<f4").reshape(n, back.point_step // 4)
    np.testing.assert_array_equal(got[:, :3], x.astype(np.float32))
    np.testing.assert_array_equal(got[:, 3], speed.astype(np.float32))

    stamp_back, frame_back, cols = cloud.decode(ours)
    assert stamp_back == stamp and frame_back == frame_id
    np.testing.assert_array_equal(cols["z"], x[:, 2].astype(np.float32))


def test_point_cloud2_refuses_bad_shapes_by_name():
    x = np.zeros((4, 3))
    with pytest.raises(ValueError, match="positions must have shape"):
        cloud.point_cloud2((0, 0), "world", np.zeros((4, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="speed must have shape"):
        cloud.point_cloud2((0, 0), "world", x, np.zeros(3))
    with pytest.raises(ValueError, match="radius must have shape"):
        cloud.point_cloud2((0, 0), "world", x, np.zeros(4), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="stamp"):
        cloud.point_cloud2((0, 10**9), "world", x, np.zeros(4))
