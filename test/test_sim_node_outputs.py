"""sim_node's output side over real DDS: particles/cloud, the publish_* switches, max_markers,
qos_reliability, and markers off by default for big scenes."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray
from rclpy.qos import ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from impetus_ros.ros.parameters import StartupRefused
from impetus_ros.wire import cloud
from impetus_ros.wire.pose_array import pose_array


def raw(peer, msg_type, topic):
    got = []
    peer.create_subscription(msg_type, topic, got.append, 10, raw=True)
    return got


def test_cloud_is_the_world_state_and_matches_the_poses(ros_node):
    node, peer, spin_until = ros_node(paused=True)  # a still world: every message is its state
    clouds, poses = raw(peer, PointCloud2, "/particles/cloud"), raw(peer, PoseArray, "/particles/poses")
    assert spin_until(lambda: len(clouds) >= 2 and len(poses) >= 2)
    world = node.world
    msg = deserialize_message(clouds[-1], PointCloud2)
    assert (msg.height, msg.width, msg.is_dense, msg.is_bigendian) == (1, world.count, True, False)
    assert [f.name for f in msg.fields] == ["x", "y", "z", "speed"]
    assert msg.point_step == 16 and msg.row_step == 16 * world.count
    assert msg.header.frame_id == "world"
    stamp, frame, cols = cloud.decode(clouds[-1])
    np.testing.assert_array_equal(np.stack([cols["x"], cols["y"], cols["z"]], 1),
                                  world.positions().astype(np.float32))
    np.testing.assert_allclose(cols["speed"], np.linalg.norm(world.velocities(), axis=1), atol=1e-6)
    # same stamp and state as the PoseArray: what a node-side numpy encoder gives
    assert clouds[-1] == cloud.point_cloud2(stamp, frame, world.positions(),
                                            np.linalg.norm(world.velocities().astype(np.float64), axis=1))
    assert poses[-1] == pose_array(stamp, frame, world.positions(), world.orientations())


def test_cloud_follows_the_moving_world(ros):
    node, peer, spin_until = ros
    clouds = raw(peer, PointCloud2, "/particles/cloud")
    assert spin_until(lambda: len(clouds) >= 5)
    stamps = [cloud.decode(c)[0] for c in clouds]
    assert stamps == sorted(stamps) and len(set(stamps)) > 1  # simulation time moves on


def test_publish_switches_and_marker_stride(ros_node):
    node, peer, spin_until = ros_node(publish_cloud=False, max_markers=10)
    clouds, markers = raw(peer, PointCloud2, "/particles/cloud"), raw(peer, MarkerArray, "/particles/markers")
    poses = raw(peer, PoseArray, "/particles/poses")
    assert spin_until(lambda: len(markers) >= 3 and len(poses) >= 3)
    assert not clouds and node.published["cloud"] == 0
    spheres = deserialize_message(markers[-1], MarkerArray).markers[1]
    stride = math.ceil(node.world.count / 10)
    assert len(spheres.points) == len(range(0, node.world.count, stride)) <= 10
    assert len(deserialize_message(poses[-1], PoseArray).poses) == node.world.count  # never decimated

    from rclpy.parameter import Parameter
    assert node.set_parameters([Parameter("publish_poses", value=False),
                                Parameter("publish_cloud", value=True)])[0].successful
    n_poses = node.published["poses"]
    assert spin_until(lambda: len(clouds) >= 3)
    node.outputs.flush()
    assert node.published["poses"] <= n_poses + 1  # at most the one already on its way


def test_qos_reliability_best_effort_and_refused_values(ros_node):
    node, peer, spin_until = ros_node(qos_reliability="best_effort")
    for topic in ("/particles/poses", "/particles/cloud", "/particles/markers"):
        (info,) = peer.get_publishers_info_by_topic(topic)
        assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT, topic
    clouds = []
    from rclpy.qos import qos_profile_sensor_data
    peer.create_subscription(PointCloud2, "/particles/cloud", clouds.append, qos_profile_sensor_data, raw=True)
    assert spin_until(lambda: len(clouds) >= 2)


def test_qos_reliability_refuses_other_values(ros_node):
    with pytest.raises(StartupRefused, match="qos_reliability: 'sometimes' is not one of reliable, best_effort"):
        ros_node(qos_reliability="sometimes")


def test_markers_default_off_for_a_big_scene(ros_node, tmp_path):
    scene = tmp_path / "big.yaml"
    scene.write_text("world: {dt: 1.0e-3, device: cpu}\n"
                     "particles:\n  - random: {count: 20001, lower: [0, 0, 0], upper: [10, 10, 10], radius: 0.01}\n"
                     "collisions: {particles: false}\n")
    node, peer, spin_until = ros_node(scene=str(scene), paused=True)
    assert node.get_parameter("publish_markers").value is False
    assert node.get_parameter("publish_cloud").value and node.get_parameter("publish_poses").value
    clouds = raw(peer, PointCloud2, "/particles/cloud")
    markers = raw(peer, MarkerArray, "/particles/markers")
    assert spin_until(lambda: len(clouds) >= 1)
    assert cloud.decode(clouds[-1])[2]["x"].shape == (20001,) and not markers
