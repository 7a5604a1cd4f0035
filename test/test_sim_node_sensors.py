"""sim_node's sensors over real DDS: what arrives on sensors/<name>/... is what the World renders,
stamped with simulation time at each sensor's rate, geometry in CameraInfo / MapMetaData / the
pose consistent with the scene, and nothing rendered for a sensor nobody listens to."""
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import MapMetaData
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from impetus_ros.physics import quaternions
from impetus_ros.wire.image import decode_32fc1
from node_helpers import collect

SCENE = str(Path(__file__).parent / "scenes" / "sensors_small.yaml")


def stamp_s(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_a_depth_camera_publishes_its_image_info_pose_and_points(ros_node):
    node, peer, spin_until = ros_node(SCENE, steps_per_tick=10)  # 5 ms a tick, 20 Hz: every 10 ticks
    depth = collect(peer, Image, "/sensors/eye/depth")
    info = collect(peer, CameraInfo, "/sensors/eye/camera_info")
    pose = collect(peer, PoseStamped, "/sensors/eye/pose")
    points = collect(peer, PointCloud2, "/sensors/eye/points")
    assert spin_until(lambda: len(depth) >= 4 and len(info) >= 4 and len(pose) >= 4 and len(points) >= 4, 60.0)
    img = decode_32fc1(depth[-1])
    assert img.shape == (24, 32) and depth[-1].header.frame_id == "eye_optical"
    # the ball sits at 0.5 m (and falls): the camera 6 cm below it looks down onto grains at <= 3 cm
    z_cam = float(pose[-1].pose.position.z)
    assert 0.0 < np.nanmin(img) and np.nanmax(img) <= z_cam + 1e-5
    assert np.isfinite(img).all()
    # each image 50 ms of simulation time after the last (the first at the first state there is)
    stamps = [stamp_s(m) for m in depth[1:]]
    np.testing.assert_allclose(np.diff(stamps), 0.05, atol=1e-6)
    c = info[-1]
    assert (c.width, c.height, c.header.frame_id, c.distortion_model) == (32, 24, "eye_optical", "plumb_bob")
    f = 16.0 / np.tan(0.5)
    np.testing.assert_allclose(c.k, [f, 0, 15.5, 0, f, 11.5, 0, 0, 1], rtol=1e-12)
    # the pose is the optical frame's: its z axis looks down, from 6 cm under the ball
    p = pose[-1].pose
    m = quaternions.to_matrix([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w])
    np.testing.assert_allclose(m[:, 2], [0, 0, -1], atol=1e-6)
    assert pose[-1].header.frame_id == "world"
    # the organized cloud of the same frames: one point per pixel, z the pixel's depth
    by_stamp = {stamp_s(m): decode_32fc1(m) for m in depth}
    cloud = next(c for c in reversed(points) if stamp_s(c) in by_stamp)
    assert (cloud.height, cloud.width, cloud.header.frame_id, cloud.is_dense) == (24, 32, "eye_optical", False)
    xyz = np.frombuffer(bytes(cloud.data), "<f4").reshape(24, 32, 3)
    np.testing.assert_array_equal(xyz[..., 2], by_stamp[stamp_s(cloud)])
    np.testing.assert_allclose(xyz[0, 0, :2], (np.array([0, 0]) - [15.5, 11.5]) * xyz[0, 0, 2] / f, rtol=1e-5)


def test_a_height_map_publishes_the_world_s_heights_and_its_grid(ros_node):
    node, peer, spin_until = ros_node(SCENE, steps_per_tick=10)
    height = collect(peer, Image, "/sensors/bed/height")
    info = collect(peer, MapMetaData, "/sensors/bed/info")
    assert spin_until(lambda: len(height) >= 3 and len(info) >= 3, 60.0)
    img = decode_32fc1(height[-1])
    assert img.shape == (30, 30)
    m = info[-1]
    assert (m.width, m.height) == (30, 30) and m.resolution == pytest.approx(0.01)
    assert (m.origin.position.x, m.origin.position.y) == pytest.approx((-0.15, -0.15))
    # grains of radius 15 mm on the floor: the bed's top is at most 3 cm; the control ball (r 5 cm,
    # falling from 0.5 m, above the centre) is the top of the cells under it
    xs = -0.145 + 0.01 * np.arange(30)
    under = np.hypot(*np.meshgrid(xs, xs)) < 0.05
    assert 0.0 <= img.min() and img[~under].max() <= 0.0301
    assert (img[~under] > 0.02).mean() > 0.3
    assert img[under].min() > 0.3
    # due at each multiple of 0.1 s of simulation time (the first at the first state there is)
    np.testing.assert_allclose(np.diff([stamp_s(h) for h in height[1:]]), 0.1, atol=1e-6)
    # the same cells as the World renders for the state the node holds, once it is paused
    node.set_parameters([Parameter("paused", value=True)])
    spin_until(lambda: False, 0.3)
    again = node.world.height_map([-0.15, -0.15], [0.15, 0.15], 0.01)
    np.testing.assert_array_equal(node.world.sensor_image("bed"), again)


def test_nothing_is_rendered_for_sensors_nobody_subscribes_to_or_when_turned_off(ros_node):
    node, peer, spin_until = ros_node(SCENE, steps_per_tick=10, publish_sensors=False)
    height = collect(peer, Image, "/sensors/bed/height")
    spin_until(lambda: False, 1.0)
    assert height == [] and node.sensor_outputs.render_seconds == 0.0
    node.set_parameters([Parameter("publish_sensors", value=True)])
    assert spin_until(lambda: len(height) >= 1, 30.0)
    assert node.sensor_outputs.published["eye/depth"] == 0  # the camera has no subscriber
