"""sim_node with rigid bodies, over real DDS: bodies/poses, the bodies' markers, /diagnostics."""
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

from impetus_ros.wire.pose_array import pose_array

SCENE = str(Path(__file__).parent / "scenes" / "bodies_box.yaml")


def raw(peer, msg_type, topic):
    got = []
    peer.create_subscription(msg_type, topic, got.append, 10, raw=True)
    return got


def test_body_poses_are_the_world_s_bodies(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE, paused=True)  # a still world: each message is its state
    got = raw(peer, PoseArray, "/bodies/poses")
    assert spin_until(lambda: len(got) >= 2)
    world = node.world
    msg = deserialize_message(got[-1], PoseArray)  # rclpy's own reader
    assert msg.header.frame_id == "world" and len(msg.poses) == world.body_count == 3
    b = world.body_state()
    x = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
    q = np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] for p in msg.poses])
    np.testing.assert_array_equal(x, b["position"].astype(np.float64))
    np.testing.assert_array_equal(q, b["orientation"].astype(np.float64))
    stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert got[-1] == pose_array(stamp, "world", b["position"], b["orientation"])


def test_nobody_subscribed_means_no_body_poses(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE)
    assert spin_until(lambda: node.world.steps > 20 and node.published["diagnostics"] > 0)
    node.outputs.flush()
    assert node.published["bodies"] == 0


def test_a_scene_without_bodies_has_no_body_topic(ros):
    node, peer, spin_until = ros
    assert "bodies" not in node.outputs.publishers
    assert spin_until(lambda: node.world.steps > 4)
    assert not peer.get_publishers_info_by_topic("/bodies/poses")


def test_markers_draw_each_body_in_its_colour_after_the_particles(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE, paused=True)
    got = raw(peer, MarkerArray, "/particles/markers")
    assert spin_until(lambda: len(got) >= 1)
    markers = deserialize_message(got[-1], MarkerArray).markers
    names = [m.ns for m in markers]
    assert names.index("particles") < names.index("bodies")
    bodies = [m for m in markers if m.ns == "bodies"]
    assert [m.type for m in bodies] == [Marker.CUBE, Marker.CYLINDER, Marker.SPHERE_LIST]
    b = node.world.body_state()
    cube, cyl, cluster = bodies
    assert (cube.scale.x, cube.scale.y, cube.scale.z) == (0.09, 0.06, 0.03)
    assert (cyl.scale.x, cyl.scale.y, cyl.scale.z) == (0.06, 0.06, 0.03)
    np.testing.assert_allclose([cube.pose.position.x, cube.pose.position.y, cube.pose.position.z],
                               b["position"][0], atol=1e-6)
    pts = np.array([[p.x, p.y, p.z] for p in cluster.points])
    np.testing.assert_allclose(pts, node.world.body_spheres()["position"][-2:], atol=1e-6)
    colours = {(m.color.r, m.color.g, m.color.b) for m in bodies}
    assert len(colours) == 3  # one each


def test_diagnostics_count_the_bodies_and_their_energy(ros_node):
    node, peer, spin_until = ros_node(scene=SCENE)
    got = []
    peer.create_subscription(DiagnosticArray, "/diagnostics", got.append, 10)
    assert spin_until(lambda: len(got) >= 1)
    values = {kv.key: kv.value for kv in got[-1].status[0].values}
    assert values["bodies"] == "3"
    assert float(values["body_kinetic_energy"]) >= 0.0
    assert "integrate_bodies" in values["stages"]
