"""impetus-bag wrench and sensors on bags that were not recorded the usual way: another type on a
wrench topic, two runs in one bag, a dot in a name, a cloud of a layout it does not read, frames
that change shape. Each is read as far as it can be, or refused in one line."""
import shutil

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from impetus_ros.bag.cli import main as bag_main
from impetus_ros.bag.reader import TYPESTORE
from impetus_ros.bag.wrenches import read_wrenches

M = TYPESTORE.types
WRENCH, POSE, CLOUD = "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/PoseStamped", "sensor_msgs/msg/PointCloud2"


def header(t, frame="world"):
    sec = int(np.floor(t))
    return M["std_msgs/msg/Header"](stamp=M["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9)),
                                    frame_id=frame)


def wrench(t, fx):
    v = M["geometry_msgs/msg/Vector3"]
    return M[WRENCH](header=header(t), wrench=M["geometry_msgs/msg/Wrench"](force=v(x=fx, y=0.0, z=0.0),
                                                                          torque=v(x=0.0, y=0.0, z=0.0)))


def pose(t):
    return M[POSE](header=header(t), pose=M["geometry_msgs/msg/Pose"](
        position=M["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=M["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))


def cloud(t, h, w, datatype=7, point_step=12):
    fields = [M["sensor_msgs/msg/PointField"](name=n, offset=4 * i, datatype=datatype, count=1)
              for i, n in enumerate("xyz")]
    data = np.zeros(h * w * point_step, np.uint8)
    return M[CLOUD](header=header(t, "cam_optical"), height=h, width=w, fields=fields, is_bigendian=False,
                    point_step=point_step, row_step=point_step * w, data=data, is_dense=False)


def bag_of(path, messages):
    """A bag of (topic, type, simulation time, message), logged in that order."""
    shutil.rmtree(path, ignore_errors=True)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for i, (topic, msgtype, _, msg) in enumerate(messages):
            if (topic, msgtype) not in conns:
                conns[topic, msgtype] = w.add_connection(topic, msgtype, typestore=TYPESTORE)
            w.write(conns[topic, msgtype], 1000 + i, TYPESTORE.serialize_cdr(msg, msgtype))
    return path


def test_another_type_on_a_wrench_topic_is_not_read(tmp_path):
    t = "/colliders/x/wrench"
    bag = bag_of(tmp_path / "b", [(t, WRENCH, 0.0, wrench(0.0, 1.0)), (t, POSE, 0.05, pose(0.05)),
                                  (t, WRENCH, 0.1, wrench(0.1, 2.0))])
    s = read_wrenches(bag)["x"]
    np.testing.assert_allclose(s.times, [0.0, 0.1])
    np.testing.assert_allclose(s.force[:, 0], [1.0, 2.0])


def test_a_second_run_in_the_bag_is_left_out_not_spliced_on(tmp_path):
    t = "/colliders/wheel/wrench"
    first = [(t, WRENCH, k / 10, wrench(k / 10, 1.0)) for k in range(10)]
    second = [(t, WRENCH, k / 10, wrench(k / 10, 2.0)) for k in range(20)]
    s = read_wrenches(bag_of(tmp_path / "b", first + second))["wheel"]
    np.testing.assert_allclose(s.times, np.arange(10) / 10)
    assert (s.force[:, 0] == 1.0).all()


def test_names_with_a_dot_get_files_of_their_own(tmp_path, capsys):
    bag = bag_of(tmp_path / "b", [(f"/colliders/{n}/wrench", WRENCH, 0.0, wrench(0.0, 1.0)) for n in ("a.x", "a.y")])
    assert bag_main(["wrench", str(bag), "--out", str(tmp_path / "o")]) == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "a.x_wrench.csv", "a.x_wrench.png", "a.y_wrench.csv", "a.y_wrench.png"]


@pytest.mark.parametrize("make, said", [
    (lambda: cloud(0.0, 2, 2, datatype=8), "only little-endian float32 x y z"),
    (lambda: cloud(0.0, 1, 4, point_step=8), "cannot be read"),
])
def test_a_cloud_it_cannot_read_is_one_line_exit_2(tmp_path, capsys, make, said):
    bag = bag_of(tmp_path / "b", [("/sensors/cam/points", CLOUD, 0.0, make())])
    assert bag_main(["sensors", str(bag), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "/sensors/cam/points at t = 0 s cannot be read" in err and said in err
    assert not (tmp_path / "o").exists()


def test_frames_that_change_shape_are_said_and_left_out(tmp_path, capsys):
    bag = bag_of(tmp_path / "b", [("/sensors/cam/points", CLOUD, 0.0, cloud(0.0, 2, 2)),
                                  ("/sensors/cam/points", CLOUD, 0.1, cloud(0.1, 3, 2))])
    assert bag_main(["sensors", str(bag), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "/sensors/cam/points: left out, its frames change shape (2x2x3, 3x2x3)" in err
    assert "holds no sensor frames" in err
