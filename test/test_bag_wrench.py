"""impetus-record records every collider's wrench by default (the robot's measurement): a node
scene with a static plate, a kinematic paddle and mesh, and the control ball, recorded with the
default topics, holds each colliders/<name>/wrench, and the plate's carries the grains' weight.
--help and docs/tools.md list exactly the topics recorded by default."""
import re
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader

from impetus_ros.bag.recorder import DEFAULT_TOPICS, TYPESTORE, Recorder, main
from impetus_ros.ros.sim_node import SimNode

REPO = Path(__file__).resolve().parents[1]
SCENE = str(REPO / "test" / "scenes" / "colliders_small.yaml")
WRENCH = "geometry_msgs/msg/WrenchStamped"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """sim_node on the collider scene and the recorder with its default topics, in one process,
    until the grains have settled on the plate and its wrench has been recorded a few times."""
    bag = tmp_path_factory.mktemp("wrench") / "run"
    rclpy.init()
    node = SimNode(parameter_overrides=[Parameter("scene", value=SCENE),
                                        Parameter("rate_hz", value=100.0),
                                        Parameter("steps_per_tick", value=4)])
    rec = Recorder(bag, DEFAULT_TOPICS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(rec)
    plate = "/colliders/plate/wrench"
    end = time.monotonic() + 30
    while time.monotonic() < end and (node.world.time < 0.4 or rec.counts.get(plate, 0) < 3):
        ex.spin_once(timeout_sec=0.02)
    names = list(node.world.collider_names)
    weight = float(node.world.state()["mass"].sum()) * 9.81
    rec.close()
    ex.shutdown()
    rec.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
    return bag, names, weight


def test_every_collider_wrench_is_recorded_by_default(recorded):
    bag, names, weight = recorded
    assert sorted(names) == ["control_sphere", "paddle", "plate", "scoop"]
    with Reader(bag) as r:
        wrenches = {c.topic: c for c in r.connections if c.msgtype == WRENCH}
        assert sorted(wrenches) == sorted(f"/colliders/{n}/wrench" for n in names)
        assert all(c.msgcount > 0 for c in wrenches.values())
        c = wrenches["/colliders/plate/wrench"]
        last = [TYPESTORE.deserialize_cdr(raw, WRENCH) for _, _, raw in r.messages([c])][-1]
    assert last.header.frame_id == "world"
    assert last.wrench.force.z == pytest.approx(-weight, rel=0.05)


def test_help_and_docs_list_exactly_the_topics_recorded_by_default(capsys):
    with pytest.raises(SystemExit):
        main(["impetus-record", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default: {' '.join(DEFAULT_TOPICS)})" in text
    docs = (REPO / "docs" / "tools.md").read_text()
    line = re.search(r"records these topics by default: (.*?)\.\s", docs, re.DOTALL)
    assert line, "docs/tools.md: no 'records these topics by default: ...' sentence"
    assert re.findall(r"`([^`]+)`", line.group(1)) == list(DEFAULT_TOPICS)
