"""numpy-built CDR bytes are byte-identical to rclpy's serializer and decode with it."""
import numpy as np
import pytest
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from impetus_ros.wire.collider_markers import CONTROL_SPHERE_COLOUR
from impetus_ros.wire.marker_types import SPHERE, MarkerAction, MarkerType
from impetus_ros.wire.markers import ShapeMarker, marker_array_writer, plane_markers, quat_z_to, speed_colors
from impetus_ros.wire.pose_array import decode_pose_array, pose_array_writer


def assert_same_wire_bytes(writer, reference: bytes):
    """Equal length and equal data bytes; only alignment padding may differ (rclpy leaves stale
    buffer bytes there; ours are zero)."""
    ours = writer.getvalue()
    assert len(ours) == len(reference)
    pad = np.zeros(len(ours), bool)
    for off, n in writer.padding:
        pad[off:off + n] = True
    a, b = np.frombuffer(ours, np.uint8), np.frombuffer(reference, np.uint8)
    diff = np.nonzero(a != b)[0]
    assert pad[diff].all(), f"data bytes differ at {diff[~pad[diff]][:10].tolist()}"
    assert not a[pad].any()


def random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return x, q


@pytest.mark.parametrize("n", [0, 1, 7, 1000])
@pytest.mark.parametrize("frame_id", ["", "w", "world", "odom_frame", "a" * 37])
def test_pose_array_bytes_equal_rclpy(n, frame_id):
    x, q = random_poses(n)
    msg = PoseArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678_901
    msg.header.frame_id = frame_id
    msg.poses = [Pose(position=Point(x=a[0], y=a[1], z=a[2]),
                      orientation=Quaternion(x=b[0], y=b[1], z=b[2], w=b[3]))
                 for a, b in zip(x.tolist(), q.tolist())]
    writer = pose_array_writer((12, 345_678_901), frame_id, x, q)
    assert_same_wire_bytes(writer, serialize_message(msg))
    ours = writer.getvalue()
    back = deserialize_message(ours, PoseArray)
    assert len(back.poses) == n and back.header.frame_id == frame_id
    if n:
        assert back.poses[-1].position.z == x[-1, 2] and back.poses[0].orientation.w == q[0, 3]
    stamp, frame, positions, orientations = decode_pose_array(ours)
    assert stamp == (12, 345_678_901) and frame == frame_id
    assert np.array_equal(positions, x) and np.array_equal(orientations, q)


def reference_markers(stamp, frame_id, x, diameter, colors, ball, planes):
    def base(ns, mid, mtype, action):
        m = Marker()
        m.header.stamp.sec, m.header.stamp.nanosec = stamp
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = ns, mid, mtype, action
        return m

    out = [base("", 0, 0, Marker.DELETEALL)]
    m = base("particles", 0, Marker.SPHERE_LIST, Marker.ADD)
    m.scale.x = m.scale.y = m.scale.z = diameter
    m.points = [Point(x=a, y=b, z=c) for a, b, c in x.tolist()]
    m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in colors.tolist()]
    out.append(m)
    if ball is not None:
        m = base("control_sphere", 0, Marker.SPHERE, Marker.ADD)
        (m.pose.position.x, m.pose.position.y, m.pose.position.z), r = ball[0].tolist(), ball[1]
        m.scale.x = m.scale.y = m.scale.z = 2 * r
        m.color = ColorRGBA(r=1.0, g=0.4, b=0.1, a=0.8)
        out.append(m)
    for i, p in enumerate(planes):
        m = base("planes", i, Marker.CUBE, Marker.ADD)
        c = -p[3] * p[:3]
        m.pose.position.x, m.pose.position.y, m.pose.position.z = c.tolist()
        qx, qy, qz, qw = quat_z_to(p[:3])
        m.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)
        m.scale.x, m.scale.y, m.scale.z = 2.0, 2.0, 0.002
        m.color = ColorRGBA(r=0.6, g=0.6, b=0.65, a=0.25)
        out.append(m)
    return MarkerArray(markers=out)


@pytest.mark.parametrize("n", [0, 1, 3, 500])
@pytest.mark.parametrize("frame_id", ["", "world", "map_x"])
@pytest.mark.parametrize("with_ball", [False, True])
def test_marker_array_bytes_equal_rclpy(n, frame_id, with_ball):
    x, _ = random_poses(n, seed=n)
    colors = speed_colors(np.linspace(0, 2, n))
    ball = (np.array([0.1, -0.2, 0.3]), 0.06) if with_ball else None
    planes = np.array([[0, 0, 1, 0.0], [1, 0, 0, 0.3], [0, -1, 0, 0.3], [0, 0, -1, 2.0]])
    shapes = [ShapeMarker("control_sphere", 0, SPHERE, (*ball[0], 0, 0, 0, 1), (0.12, 0.12, 0.12),
                          CONTROL_SPHERE_COLOUR)] if with_ball else []
    writer = marker_array_writer((3, 5), frame_id, x, 0.03, colors, shapes + plane_markers(planes))
    ref = reference_markers((3, 5), frame_id, x, 0.03, colors, ball, planes)
    assert_same_wire_bytes(writer, serialize_message(ref))
    ours = writer.getvalue()
    back = deserialize_message(ours, MarkerArray)
    assert back.markers[0].action == Marker.DELETEALL
    assert back.markers[1].type == Marker.SPHERE_LIST and len(back.markers[1].points) == n


def test_quat_z_to_rotates_z_onto_normal():
    for n in ([0, 0, 1], [0, 0, -1], [1, 0, 0], [0.6, 0, 0.8]):
        x, y, z, w = quat_z_to(np.array(n, float))
        # rotate (0,0,1) by q: third column of the rotation matrix
        col = [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)]
        np.testing.assert_allclose(col, n, atol=1e-12)


def test_the_marker_type_table_is_visualization_msgs_own():
    for t in MarkerType:
        assert int(t) == getattr(Marker, t.name), t
    for a in MarkerAction:
        assert int(a) == getattr(Marker, a.name), a
