"""The recorder keeps particles/cloud; rosbags and mcap-ros2 read it back as the world's state at
each stamp; impetus-bag plot draws from the cloud alone."""
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from impetus_ros.bag import inspect
from impetus_ros.bag.recorder import DEFAULT_TOPICS, TYPESTORE, Recorder
from impetus_ros.ros.sim_node import SimNode

REPO = Path(__file__).resolve().parents[1]
SCENE = str(REPO / "test" / "scenes" / "small_box.yaml")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    bag = tmp_path_factory.mktemp("bags") / "cloud_run"
    rclpy.init()
    node = SimNode(parameter_overrides=[Parameter("scene", value=SCENE),
                                        Parameter("steps_per_tick", value=10)])
    rec = Recorder(bag, ["particles/cloud", "/diagnostics"])
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(rec)
    states = {}
    publish = node.publish_state

    def publish_and_remember():
        if node.pub_cloud.get_subscription_count():
            s = node.world.state()
            states[node._stamp()] = (s["position"].copy(), np.linalg.norm(s["velocity"], axis=1))
        publish()
    node.publish_state = publish_and_remember
    node.pub_timer.destroy()
    node.pub_timer = node.create_timer(1 / 30, node.publish_state)
    end = time.monotonic() + 60
    while time.monotonic() < end and (node.sim_time < 0.6 or len(rec.connections) < 2):
        ex.spin_once(timeout_sec=0.01)
    for t in (node.pub_timer, node.step_timer, node.diag_timer):
        t.cancel()
    node.outputs.flush()
    drain = time.monotonic() + 1.5
    while time.monotonic() < drain:
        ex.spin_once(timeout_sec=0.01)
    rec.close()
    published = dict(node.published)
    ex.shutdown()
    rec.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
    return bag, states, published


def test_default_topics_include_the_cloud():
    assert "particles/cloud" in DEFAULT_TOPICS


def test_rosbags_reads_the_cloud_as_the_state_at_each_stamp(recorded):
    bag, states, published = recorded
    clouds = inspect.read_cloud(bag)
    assert len(clouds) == published["cloud"] > 5
    by_time = {sec + 1e-9 * nsec: v for (sec, nsec), v in states.items()}
    for t, x, speed in clouds:
        ref_x, ref_speed = by_time[min(by_time, key=lambda s: abs(s - t))]
        np.testing.assert_array_equal(x, ref_x.astype(np.float32))
        np.testing.assert_allclose(speed, ref_speed, rtol=1e-6, atol=1e-7)
    # rosbags' own deserializer agrees with ours on the layout
    from rosbags.rosbag2 import Reader
    with Reader(bag) as r:
        (conn,) = [c for c in r.connections if c.topic == "/particles/cloud"]
        _, _, raw = next(r.messages(connections=[conn]))
        msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
    assert conn.msgtype == "sensor_msgs/msg/PointCloud2"
    assert [f.name for f in msg.fields] == ["x", "y", "z", "speed"] and msg.is_dense
    pts = np.frombuffer(msg.data.tobytes(), "<f4").reshape(msg.width, 4)
    np.testing.assert_array_equal(pts[:, :3], clouds[0][1])


def test_mcap_ros2_decodes_the_cloud(recorded):
    from mcap_ros2.reader import read_ros2_messages
    bag, _, published = recorded
    (mcap_file,) = bag.glob("*.mcap")
    msgs = [m.ros_msg for m in read_ros2_messages(str(mcap_file), topics=["/particles/cloud"])]
    assert len(msgs) == published["cloud"]
    first = inspect.read_cloud(bag)[0]
    m = msgs[0]
    assert m.width == len(first[1]) and m.point_step == 16 and m.row_step == 16 * m.width
    pts = np.frombuffer(bytes(m.data), "<f4").reshape(m.width, 4)
    np.testing.assert_array_equal(pts[:, 3], first[2])


def test_plot_draws_from_the_cloud(recorded, tmp_path):
    bag, _, _ = recorded
    assert not inspect.read_poses(bag)  # only the cloud was recorded
    out = inspect.plot(bag, out_dir=tmp_path)
    assert [p.name for p in out] == ["preview.png", "energy.png"]
    import imageio.v3 as iio
    img = iio.imread(out[0])
    assert img.shape[0] > 100 and img[..., :3].std() > 10  # points were drawn, not a blank page
