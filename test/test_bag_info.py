"""impetus-bag info shows both clocks, labelled: receive time (when the recorder got each message,
wall clock) and simulation time (the header stamps, /clock). A run ten times slower than real time
spans 10 s of receive time and 1 s of simulation time."""
import re

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from test_bag_samples import BLOB, CLOCK, TYPESTORE

from impetus_ros.bag.cli import main
from impetus_ros.bag.inspect import info
from impetus_ros.wire.markers import marker_array, speed_colors
from impetus_ros.wire.pose_array import pose_array
from impetus_ros.wire.stamp import split_stamp

WALL = 1_700_000_000_000_000_000  # ns: receive times start here


def write_slow_run(path):
    """11 messages per topic, received 1 s apart and stamped 0.1 s apart of simulation time
    (starting at 2.0 s); /blob carries no stamp."""
    t = TYPESTORE.types
    x = np.zeros((2, 3))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        poses = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray",
                                 typestore=TYPESTORE)
        markers = w.add_connection("/particles/markers", "visualization_msgs/msg/MarkerArray",
                                   typestore=TYPESTORE)
        clock = w.add_connection("/clock", CLOCK, typestore=TYPESTORE)
        blob = w.add_connection("/blob", BLOB, typestore=TYPESTORE)
        for k in range(11):
            log = WALL + k * 1_000_000_000
            sec, nsec = split_stamp(2.0 + 0.1 * k)
            w.write(poses, log, pose_array((sec, nsec), "world", x, np.tile([0, 0, 0, 1.0], (2, 1))))
            w.write(markers, log + 1, marker_array((sec, nsec), "world", x, 0.02,
                                                   speed_colors(np.zeros(2)), []))
            now = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
            w.write(clock, log + 2, TYPESTORE.serialize_cdr(t[CLOCK](clock=now), CLOCK))
            msg = t[BLOB](layout=t["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                          data=np.zeros(4, dtype=np.uint8))
            w.write(blob, log + 3, TYPESTORE.serialize_cdr(msg, BLOB))
    return path


def test_info_shows_receive_and_simulation_time_labelled(tmp_path):
    text = info(write_slow_run(tmp_path / "slow"))
    lines = text.splitlines()
    assert re.search(r"receive time \(wall clock.*\): 10\.000 s", text), text
    assert re.search(r"simulation time \(header stamps, /clock\): 2\.000 \.\. 3\.000 s, "
                     r"1\.000 s", text), text
    for topic in ("/particles/poses", "/particles/markers", "/clock"):
        line = next(ln for ln in lines if ln.split()[0] == topic)
        assert re.search(r"11 msgs\s+receive\s+1\.00 Hz\s+10\.000 s\s+simulation\s+10\.00 Hz\s+"
                         r"1\.000 s", line), line
    blob = next(ln for ln in lines if ln.split()[0] == "/blob")
    assert re.search(r"receive\s+1\.00 Hz\s+10\.000 s\s+simulation\s+(-\s+){2}", blob), blob


def test_the_cli_prints_the_same(tmp_path, capsys):
    bag = write_slow_run(tmp_path / "slow")
    assert main(["info", str(bag)]) == 0
    assert capsys.readouterr().out.strip() == info(bag)
