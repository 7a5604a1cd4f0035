"""A run with sensors recorded by impetus-record's default topics and read back by impetus-bag:
every sensor topic is in the bag, and `impetus-bag sensors` writes the frames the node sent."""
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from impetus_ros.bag.cli import main as bag_main
from impetus_ros.bag.inspect import info
from impetus_ros.bag.recorder import DEFAULT_TOPICS, Recorder
from impetus_ros.ros.sim_node import SimNode

SCENE = str(Path(__file__).parent / "scenes" / "sensors_small.yaml")
TOPICS = ["/sensors/eye/depth", "/sensors/eye/camera_info", "/sensors/eye/pose", "/sensors/eye/points",
          "/sensors/bed/height", "/sensors/bed/info"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    bag = tmp_path_factory.mktemp("sensors") / "run"
    rclpy.init()
    node = SimNode(parameter_overrides=[Parameter("scene", value=SCENE), Parameter("rate_hz", value=100.0),
                                        Parameter("steps_per_tick", value=10)])
    rec = Recorder(bag, DEFAULT_TOPICS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(rec)
    end = time.monotonic() + 40
    while time.monotonic() < end and min(rec.counts.get(t, 0) for t in TOPICS) < 3:
        ex.spin_once(timeout_sec=0.02)
    rec.close()
    ex.shutdown()
    rec.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
    return bag


def test_every_sensor_topic_is_recorded_by_default(recorded):
    bag = recorded
    text = info(bag)
    for topic in TOPICS:
        assert topic in text


def test_impetus_bag_sensors_writes_the_frames(recorded, tmp_path, capsys):
    bag = recorded
    assert bag_main(["sensors", str(bag), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "eye_depth.npz" in out and "bed_height.png" in out
    depth = np.load(tmp_path / "eye_depth.npz")
    height = np.load(tmp_path / "bed_height.npz")
    assert depth["frames"].shape[1:] == (24, 32) and height["frames"].shape[1:] == (30, 30)
    assert len(depth["times"]) >= 3 and np.all(np.diff(depth["times"]) > 0)
    # the geometry to use them: the camera's K as its camera_info has it, the height map's grid
    f = 16.0 / np.tan(0.5)
    np.testing.assert_allclose(depth["K"], [[f, 0, 15.5], [0, f, 11.5], [0, 0, 1]], rtol=1e-12)
    assert str(depth["frame_id"]) == "eye_optical" and str(height["frame_id"]) == "world"
    assert float(height["resolution"]) == pytest.approx(0.01)
    np.testing.assert_allclose(height["lower"], [-0.15, -0.15])
    # the camera's organized cloud: one point per pixel, z its depth in the frame of the same time
    points = np.load(tmp_path / "eye_points.npz")
    assert points["frames"].shape[1:] == (24, 32, 3) and "eye_points.png" not in out
    same = np.intersect1d(points["times"], depth["times"])
    assert len(same) >= 1
    t = same[-1]
    np.testing.assert_array_equal(points["frames"][points["times"] == t][0][..., 2],
                                  depth["frames"][depth["times"] == t][0])
    # the height map: grains (r 15 mm) on the floor, under the falling ball
    assert 0.0 <= height["frames"].min() and np.median(height["frames"][-1]) <= 0.0301
