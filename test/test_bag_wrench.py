"""impetus-record records every collider's wrench by default (the robot's measurement): a node
scene with a static plate, a kinematic paddle and mesh, and the control ball, recorded with the
default topics, holds each colliders/<name>/wrench, and the plate's carries the grains' weight.
--help and docs/tools.md list exactly the topics recorded by default."""
import re
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader

from impetus_ros.bag import BagError
from impetus_ros.bag.cli import main as bag_main
from impetus_ros.bag.recorder import DEFAULT_TOPICS, TYPESTORE, Recorder, main
from impetus_ros.bag.render import render_still
from impetus_ros.bag.wrenches import read_wrenches, wrench_lines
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


def recorded_rows(bag, name):
    """(stamp s, fx fy fz tx ty tz) of every message on the collider's topic, read with rosbags."""
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == f"/colliders/{name}/wrench"]
        msgs = [TYPESTORE.deserialize_cdr(raw, WRENCH) for _, _, raw in r.messages(conns)]
    return np.array([(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.wrench.force.x, m.wrench.force.y,
                      m.wrench.force.z, m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z) for m in msgs])


def test_impetus_bag_wrench_writes_each_collider_s_series(recorded, tmp_path, capsys):
    bag, names, weight = recorded
    assert bag_main(["wrench", str(bag), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in names:
        assert f"{name}_wrench.csv" in out and (tmp_path / f"{name}_wrench.png").is_file()
        table = np.loadtxt(tmp_path / f"{name}_wrench.csv", delimiter=",", skiprows=1, ndmin=2)
        rows = recorded_rows(bag, name)
        rows = rows[np.argsort(rows[:, 0], kind="stable")]
        np.testing.assert_allclose(table, rows, rtol=1e-8, atol=1e-12)
        assert np.all(np.diff(table[:, 0]) > 0)
    plate = np.loadtxt(tmp_path / "plate_wrench.csv", delimiter=",", skiprows=1)
    assert plate[-1, 3] == pytest.approx(-weight, rel=0.05)  # the plate carries the grains


def test_the_movie_writes_each_collider_s_latest_wrench_on_its_frames(recorded):
    bag, names, weight = recorded
    series = read_wrenches(bag)
    last = recorded_rows(bag, "plate")[-1]
    lines = wrench_lines(series, float(last[0]))
    assert [line.split(":")[0] for line in lines] == sorted(names)
    assert f"{last[3]:+.3g}" in next(line for line in lines if line.startswith("plate:"))
    assert wrench_lines(series, -1.0) == []  # before any message: nothing to show
    plain = render_still(bag, float(last[0]), size=(320, 180), wrench=False)
    shown = render_still(bag, float(last[0]), size=(320, 180))
    changed = np.nonzero(np.any(plain != shown, axis=2))
    assert len(changed[0]) > 200  # the text and its box
    # only the top-left panel: 4 lines of text under a tenth of the frame's height each
    assert changed[0].max() < 0.6 * 180 and changed[0].min() >= 8 and changed[1].min() >= 8
    # one collider's: one line, a smaller panel
    only = render_still(bag, float(last[0]), size=(320, 180), wrench=["plate"])
    rows = np.nonzero(np.any(plain != only, axis=2))[0]
    assert 0 < rows.max() < changed[0].max()
    with pytest.raises(BagError, match=r"--wrench-of wheel: .* has no colliders/<name>/wrench of it \(it has: "):
        render_still(bag, float(last[0]), size=(320, 180), wrench=["wheel"])


def test_wrench_refuses_a_bad_bag_or_out_and_creates_nothing(recorded, tmp_path, capsys):
    bag, _, _ = recorded
    missing = tmp_path / "typo"
    assert bag_main(["wrench", str(missing)]) == 2
    assert "no such bag directory" in capsys.readouterr().err and not missing.exists()
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    assert bag_main(["wrench", str(bag), "--out", str(a_file)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a directory (--out names the directory" in err
    assert bag_main(["wrench", str(bag), "--out", str(a_file / "sub")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert bag_main(["wrench", str(a_file)]) == 2
    assert "not a bag directory" in capsys.readouterr().err


def test_a_bag_without_wrenches_is_said_with_exit_1_and_nothing_made(tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer

    bag = tmp_path / "no_wrench"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=TYPESTORE)
    out = tmp_path / "out"
    assert bag_main(["wrench", str(bag), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "holds no collider wrench" in err and not out.exists()
    assert bag_main(["sensors", str(bag), "--out", str(out)]) == 1
    assert "holds no sensor frames" in capsys.readouterr().err and not out.exists()


def test_an_export_that_fails_leaves_no_partial_file(tmp_path):
    from impetus_ros.bag import BagError
    from impetus_ros.bag.export_files import written

    target = tmp_path / "a.csv"
    with pytest.raises(BagError, match=f"cannot write {target}: No space left on device"):
        with written(target) as part:
            part.write_text("half")
            raise OSError(28, "No space left on device")
    with pytest.raises(KeyboardInterrupt):
        with written(target) as part:
            part.write_text("half")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    with written(target) as part:
        part.write_text("whole")
    assert target.read_text() == "whole" and list(tmp_path.iterdir()) == [target]
