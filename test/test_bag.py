"""Record a short run and read it back with two independent readers (rosbags, mcap-ros2-support)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader

from impetus_ros.bag import inspect
from impetus_ros.bag.recorder import TYPESTORE, Recorder
from impetus_ros.bag.reindex import reindex
from impetus_ros.ros.sim_node import SimNode

REPO = Path(__file__).resolve().parents[1]
SCENE = str(REPO / "test" / "scenes" / "small_box.yaml")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Run sim_node and the recorder in one process; remember the world's state at each stamp."""
    bag = tmp_path_factory.mktemp("bags") / "run"
    rclpy.init()
    node = SimNode(parameter_overrides=[Parameter("scene", value=SCENE),
                                        Parameter("steps_per_tick", value=10)])
    rec = Recorder(bag, ["particles/poses", "particles/markers", "/clock", "/diagnostics"])
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(rec)
    states = {}
    publish = node.publish_state

    def publish_and_remember():
        if node.pub_poses.get_subscription_count():
            states[node._stamp()] = node.world.state()["position"].copy()
        publish()
    node.publish_state = publish_and_remember
    node.pub_timer.destroy()
    node.pub_timer = node.create_timer(1 / 30, node.publish_state)
    end = time.monotonic() + 60
    while time.monotonic() < end and (node.sim_time < 1.2 or len(rec.connections) < 4):
        ex.spin_once(timeout_sec=0.01)
    for t in (node.pub_timer, node.step_timer, node.diag_timer):
        t.cancel()  # nothing more is published
    drain = time.monotonic() + 2
    while time.monotonic() < drain:
        ex.spin_once(timeout_sec=0.01)
    hashes = {t: node.get_publishers_info_by_topic(t)[0].topic_type_hash
              for t in rec.connections}
    rec.close()
    counts = dict(node.published), dict(rec.counts)
    ex.shutdown()
    rec.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
    return bag, states, counts, hashes


def test_bag_layout_is_rosbag2_v9_mcap_with_offered_qos(recorded):
    bag, _, _, hashes = recorded
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run.mcap"]
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert set(topics) == {"/particles/poses", "/particles/markers", "/clock", "/diagnostics"}
    for name, tm in topics.items():
        assert tm["serialization_format"] == "cdr"
        qos = tm["offered_qos_profiles"]
        assert qos and qos[0]["reliability"] == "reliable"  # what sim_node offers
        h = hashes[name]
        assert tm["type_description_hash"] == f"RIHS{h.version:02d}_{h.value.hex()}"  # as on the graph


def test_message_counts_match_what_was_published(recorded):
    bag, _, (published, written), _ = recorded
    with Reader(bag) as r:
        in_bag = {c.topic: c.msgcount for c in r.connections}
    assert in_bag == written
    assert in_bag["/particles/poses"] == published["poses"] > 10
    assert in_bag["/particles/markers"] == published["markers"]
    assert in_bag["/clock"] == published["clock"]
    assert in_bag["/diagnostics"] == published["diagnostics"] >= 1


def test_rosbags_reader_decodes_the_world_states(recorded):
    bag, states, (published, _), _ = recorded
    seen = 0
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == "/particles/poses"]
        for c, _, raw in r.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, c.msgtype)
            x = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
            np.testing.assert_array_equal(x, states[(msg.header.stamp.sec, msg.header.stamp.nanosec)])
            assert msg.header.frame_id == "world"
            seen += 1
    assert seen == published["poses"]  # a tick that did not step publishes its stamp again


def test_mcap_ros2_decoder_reads_the_same(recorded):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag, states, (published, _), _ = recorded
    seen, kinds = 0, set()
    with open(bag / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            kinds.add(channel.topic)
            if channel.topic == "/particles/poses":
                x = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
                np.testing.assert_array_equal(x, states[(msg.header.stamp.sec, msg.header.stamp.nanosec)])
                seen += 1
            elif channel.topic == "/particles/markers":
                assert msg.markers[0].action == 3 and len(msg.markers[1].points) == 49
    assert seen == published["poses"]  # a tick that did not step publishes its stamp again
    assert kinds == {"/particles/poses", "/particles/markers", "/clock", "/diagnostics"}


def test_info_and_preview_png(recorded, tmp_path):
    import matplotlib.image as mpimg

    bag, _, _, _ = recorded
    text = inspect.info(bag)
    assert "/particles/poses" in text and "geometry_msgs/msg/PoseArray" in text and "Hz" in text
    preview, energy = inspect.plot(bag, times=[0.2, 1.0], out_dir=tmp_path)
    for png in (preview, energy):
        img = mpimg.imread(png)
        assert img.shape[0] > 200 and img[..., :3].std() > 0.05  # not blank
        # more than background and axes: many distinct colours (particles coloured by speed)
        assert len(np.unique(img[..., :3].reshape(-1, 3).round(2), axis=0)) > 50


def test_killed_recording_is_recovered_by_reindex(tmp_path):
    """SIGKILL leaves no metadata.yaml; reindex keeps every message of the complete chunks."""
    env = dict(os.environ)
    bag = tmp_path / "killed"
    node = subprocess.Popen([sys.executable, "-m", "impetus_ros.ros.sim_node", "--ros-args",
                             "-p", f"scene:={REPO / 'config' / 'default.yaml'}", "-p", "device:=cpu",
                             "-p", "steps_per_tick:=1", "-p", "publish_rate_hz:=50.0"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rec = subprocess.Popen([sys.executable, "-m", "impetus_ros.bag.recorder", "-o", str(bag),
                            "--topics", "particles/poses", "/clock"], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        mcap = bag / "killed.mcap"
        end = time.monotonic() + 90
        while time.monotonic() < end and not (mcap.exists() and mcap.stat().st_size > 2_200_000):
            time.sleep(0.2)  # > 2 chunks of ~1 MiB flushed
        assert mcap.exists() and mcap.stat().st_size > 2_200_000
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(30)
        rec.kill()
    assert not (bag / "metadata.yaml").exists()
    out = reindex(bag).out
    with Reader(out) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        assert counts["/particles/poses"] >= 10  # 2 MiB of 143 kB PoseArrays
        for c, _, raw in r.messages(connections=[c for c in r.connections if c.topic == "/particles/poses"]):
            assert len(TYPESTORE.deserialize_cdr(raw, c.msgtype).poses) == 2560


def test_sigint_closes_the_bag_cleanly(tmp_path):
    bag = tmp_path / "interrupted"
    node = subprocess.Popen([sys.executable, "-m", "impetus_ros.ros.sim_node", "--ros-args",
                             "-p", f"scene:={SCENE}", "-p", "device:=cpu"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rec = subprocess.Popen([sys.executable, "-m", "impetus_ros.bag.recorder", "-o", str(bag)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not (bag / "interrupted.mcap").exists():
            time.sleep(0.1)
        time.sleep(5.0)  # record a while: the node starts and is discovered within ~4 s, loaded
        rec.send_signal(signal.SIGINT)
        out, _ = rec.communicate(timeout=30)
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(30)
        rec.kill()
    assert rec.returncode == 0, out
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/particles/poses"] > 0 and counts["/clock"] > 0
    with Reader(bag) as r:  # and it reads back whole
        assert r.message_count == sum(counts.values())


def test_a_sigint_whose_interrupt_was_lost_still_closes_the_bag(tmp_path, monkeypatch, capsys):
    """SIGINT shuts rclpy's context down; when its KeyboardInterrupt is raised inside a finalizer
    Python drops it, and the recorder's next spin meets the dead context (an RCLError): still a
    clean stop with the bag closed, exit 0."""
    from rclpy._rclpy_pybind11 import RCLError

    from impetus_ros.bag import recorder

    calls = []

    def spin_once(node, timeout_sec=None):
        calls.append(1)
        if len(calls) == 3:
            rclpy.shutdown()  # what the SIGINT handler does
            raise RCLError("failed to create timer: the given context is not valid")

    monkeypatch.setattr(recorder.rclpy, "spin_once", spin_once)
    bag = tmp_path / "interrupted"
    assert recorder.main(["impetus-record", "-o", str(bag)]) == 0
    assert f"impetus-record: wrote {bag}" in capsys.readouterr().out
    assert (bag / "metadata.yaml").is_file()
