"""The depth camera's organized PointCloud2 against rclpy's own serializer."""
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

from impetus_ros.wire import cloud
from impetus_ros.wire.depth_points import depth_points


def reference(stamp, frame_id, points):
    msg = PointCloud2()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = points.shape[:2]
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate("xyz")]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * points.shape[1]
    msg.data = points.astype("<f4").tobytes()
    msg.is_dense = False
    return msg


@pytest.mark.parametrize("shape", [(1, 1), (3, 5), (48, 64)])
@pytest.mark.parametrize("frame_id", ["", "front_optical", "a" * 37])
def test_depth_points_equal_rclpy_in_every_data_byte(shape, frame_id):
    rng = np.random.default_rng(shape[0] + 7 * shape[1])
    points = rng.normal(size=(*shape, 3)).astype(np.float32)
    points[0, 0] = np.nan  # a pixel without a return
    stamp = (4, 250_000_000)
    ours = depth_points(stamp, frame_id, points)
    ref = serialize_message(reference(stamp, frame_id, points))
    assert len(ours) == len(ref)
    a, b = np.frombuffer(ours, np.uint8), np.frombuffer(ref, np.uint8)
    pad = np.zeros(len(a), bool)
    for off, k in cloud.layout_prefix(stamp, frame_id, *shape, ("x", "y", "z")).padding:
        pad[off:off + k] = True
    diff = np.nonzero(a != b)[0]
    assert pad[diff].all(), f"data bytes differ at {diff[~pad[diff]][:10].tolist()}"
    back = deserialize_message(ours, PointCloud2)
    assert (back.height, back.width, back.point_step, back.row_step, back.is_dense) == \
        (*shape, 12, 12 * shape[1], False)
    got = np.frombuffer(bytes(back.data), "<f4").reshape(*shape, 3)
    np.testing.assert_array_equal(got, points)
    _, frame, cols = cloud.decode(ours)
    assert frame == frame_id
    np.testing.assert_array_equal(cols["z"], points[..., 2].ravel())


def test_depth_points_refuse_a_flat_array():
    with pytest.raises(ValueError, match=r"shape \(height, width, 3\)"):
        depth_points((0, 0), "c", np.zeros((5, 3), np.float32))
