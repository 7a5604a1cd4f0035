"""sim_node with colliders, over real DDS: colliders/<name>/pose moves a kinematic collider (with
the control ball's checks), colliders/<name>/wrench reports what the grains push it with, and
the markers draw every collider."""
import math
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

SCENE = str(Path(__file__).parent / "scenes" / "colliders_small.yaml")


def pose(x, y, z, q=(0.0, 0.0, 0.0, 1.0), stamp=0.0, frame="world"):
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1) * 1e9))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = q
    return msg


def test_a_collider_pose_topic_moves_and_turns_it_and_bad_poses_are_refused(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE)
    pub = peer.create_publisher(PoseStamped, "/colliders/paddle/pose", 10)
    world = node.world
    assert spin_until(lambda: pub.get_subscription_count() > 0)
    half = math.radians(10.0)
    q1 = (0.0, 0.0, math.sin(half), math.cos(half))  # 20 degrees about z
    pub.publish(pose(0.1, 0.0, 0.4, stamp=1.0))
    assert spin_until(lambda: world.collider_pose("paddle")[0][0] == 0.1)
    pub.publish(pose(0.1, 0.0, 0.4, q1, stamp=1.1))  # turned 20 deg in 0.1 s of stamps
    assert spin_until(lambda: abs(world.collider_velocity("paddle")[1][2]) > 0)
    np.testing.assert_allclose(world.collider_velocity("paddle")[1], [0, 0, math.radians(20) / 0.1], rtol=1e-6)
    before = world.collider_pose("paddle")[0].copy()
    for bad in (pose(math.nan, 0, 0.4, stamp=1.2), pose(0.1, 0, 0.4, frame="map", stamp=1.3),
                pose(0.1, 0, 0.4, q=(0.0, 0.0, 0.0, 0.0), stamp=1.4)):
        pub.publish(bad)
    assert spin_until(lambda: sum(node.reject.counts.values()) >= 3)
    assert {"position", "frame", "orientation"} <= set(node.reject.counts)
    assert np.abs(world.collider_pose("paddle")[0] - before).max() < 0.5  # still where it was heading
    assert peer.get_subscriptions_info_by_topic("/colliders/scoop/pose")
    # static: listened to, so that a pose sent there is refused with the reason (not unheard)
    assert peer.get_subscriptions_info_by_topic("/colliders/plate/pose")


def test_the_wrench_topic_carries_the_weight_on_the_plate(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE)
    got = []
    peer.create_subscription(WrenchStamped, "/colliders/plate/wrench", got.append, 10)
    assert spin_until(lambda: node.world.time > 0.4 and len(got) > 3, timeout=20)
    mg = float(node.world.state()["mass"].sum()) * 9.81
    last = got[-1]
    assert last.header.frame_id == "world"
    assert last.wrench.force.z == pytest.approx(-mg, rel=0.05)
    assert abs(last.wrench.force.x) < 0.05 * mg and abs(last.wrench.force.y) < 0.05 * mg
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
    assert stamps == sorted(stamps)


def test_markers_draw_every_collider(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE, paused=True)
    got = []
    peer.create_subscription(MarkerArray, "/particles/markers", got.append, 10, raw=True)
    assert spin_until(lambda: len(got) >= 1)
    markers = [m for m in deserialize_message(got[-1], MarkerArray).markers if m.ns == "colliders"]
    assert [m.type for m in markers] == [Marker.CUBE, Marker.CUBE, Marker.TRIANGLE_LIST]
    plate, paddle, scoop = markers
    assert (plate.scale.x, plate.scale.y, plate.scale.z) == (0.4, 0.4, 0.02)
    assert paddle.pose.position.z == 0.4 and scoop.pose.position.x == 0.5
    spec = node.world.collider_specs[node.world.collider_names.index("scoop")]
    assert len(scoop.points) == 3 * len(spec.triangles)
    assert any(m.ns == "control_sphere" for m in deserialize_message(got[-1], MarkerArray).markers)
