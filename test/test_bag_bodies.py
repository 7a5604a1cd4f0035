"""Bags with rigid bodies: impetus-bag info lists bodies/poses, plot draws the bodies over the
grains in their own colour, and the recorder records them by default."""
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from impetus_ros.bag import inspect
from impetus_ros.bag.recorder import DEFAULT_TOPICS
from impetus_ros.wire.pose_array import pose_array

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
RED = np.array([0xd6, 0x27, 0x28]) / 255.0  # matplotlib's tab:red, the bodies' colour in plot


def write(path: Path, bodies: bool):
    rng = np.random.default_rng(0)
    grains = rng.uniform(-0.2, 0.2, (200, 3))
    boxes = np.array([[0.0, 0.0, 0.1], [0.1, 0.1, 0.1]])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (200, 1))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        particles = w.add_connection("/particles/poses", POSE_ARRAY, typestore=TYPESTORE)
        body = w.add_connection("/bodies/poses", POSE_ARRAY, typestore=TYPESTORE) if bodies else None
        for k in range(5):
            t = (k * 10**8) // 10**9, (k * 10**8) % 10**9
            w.write(particles, k * 10**8, pose_array(t, "world", grains, q))
            if body is not None:
                w.write(body, k * 10**8, pose_array(t, "world", boxes + 0.01 * k, q[:2]))


def red_pixels(png: Path) -> int:
    import matplotlib.image as mpimg
    img = mpimg.imread(png)[..., :3]
    return int((np.abs(img - RED).max(axis=2) < 0.08).sum())


def test_plot_draws_the_bodies_in_their_own_colour(tmp_path):
    write(tmp_path / "with", bodies=True)
    write(tmp_path / "without", bodies=False)
    with_png = inspect.plot(tmp_path / "with", out_dir=tmp_path / "a")[0]
    without_png = inspect.plot(tmp_path / "without", out_dir=tmp_path / "b")[0]
    assert red_pixels(with_png) > 50
    assert red_pixels(without_png) == 0
    bodies = inspect.read_poses(tmp_path / "with", inspect.BODIES)
    assert len(bodies) == 5 and bodies[-1][1].shape == (2, 3)
    np.testing.assert_allclose(bodies[-1][1][0], [0.04, 0.04, 0.14])


def test_info_lists_the_body_topic_and_the_recorder_records_it(tmp_path):
    write(tmp_path / "bag", bodies=True)
    assert "/bodies/poses" in inspect.info(tmp_path / "bag")
    assert "bodies/poses" in DEFAULT_TOPICS
