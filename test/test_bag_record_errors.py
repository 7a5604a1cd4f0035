"""impetus-record where it cannot write: one clear line, exit 2, and what was recorded stays readable."""
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rosbags.rosbag2 import Reader
from std_msgs.msg import UInt8MultiArray
from test_bag_samples import fill, run_module, small_filesystem

RECORDER = "impetus_ros.bag.recorder"


def one_error_line(rc, err, *words):
    assert rc == 2, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("impetus-record: ")]
    assert len(lines) == 1, err
    for w in words:
        assert str(w) in lines[0], (w, err)


@pytest.mark.parametrize("where", ["under_a_file", "/proc", "/sys"])
def test_an_output_that_cannot_be_created_is_one_clear_line(where, tmp_path):
    if where == "under_a_file":
        (tmp_path / "file").write_text("not a directory")
        out = tmp_path / "file" / "bag"
    else:
        out = f"{where}/impetus_record_test_bag"
    rc, _, err = run_module(RECORDER, "-o", out, "--duration", "1")
    one_error_line(rc, err, out)


def test_a_disk_full_from_the_start_is_one_clear_line_and_leaves_no_bag(tmp_path):
    with small_filesystem(tmp_path / "disk", "1m") as disk:
        fill(disk)
        rc, _, err = run_module(RECORDER, "-o", disk / "bag", "--duration", "1")
        one_error_line(rc, err, disk / "bag", "No space left on device")
        assert [p.name for p in disk.iterdir()] == ["filler"]


def test_a_disk_that_fills_up_while_recording_leaves_a_readable_bag(tmp_path):
    """A real full filesystem (tmpfs of 3 MiB): 100 kB messages at 100 Hz fill it in a second."""
    from mcap.reader import make_reader

    with small_filesystem(tmp_path / "disk", "3m") as disk:
        bag = disk / "bag"
        rec = subprocess.Popen([sys.executable, "-m", RECORDER, "-o", str(bag), "--topics", "/blob"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node("blob_publisher", context=ctx)
        pub = node.create_publisher(UInt8MultiArray, "/blob", 10)
        msg = UInt8MultiArray(data=np.arange(100_000, dtype=np.uint8).tobytes())
        node.create_timer(0.01, lambda: pub.publish(msg))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            end = time.monotonic() + 60
            while rec.poll() is None and time.monotonic() < end:
                ex.spin_once(timeout_sec=0.01)
        finally:
            ex.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
            rec.kill()
            out, err = rec.communicate()
        one_error_line(rec.returncode, err, bag, "No space left on device", "readable")
        assert (bag / "metadata.yaml").exists()
        with Reader(bag) as r:
            kept = r.message_count
            assert kept == sum(1 for _ in r.messages()) > 0
            assert [c.topic for c in r.connections] == ["/blob"]
        with open(bag / "bag.mcap", "rb") as f:
            assert sum(1 for _ in make_reader(f).iter_messages()) == kept


def test_a_bag_name_too_long_is_one_line(tmp_path):
    out = tmp_path / ("x" * 300)
    rc, _, err = run_module(RECORDER, "-o", out, "--duration", "1")
    assert rc == 2 and "Traceback" not in err
    assert [ln for ln in err.splitlines() if ln.startswith("impetus-record:")] == [
        f"impetus-record: cannot create bag {out}: File name too long"]


@pytest.mark.parametrize("name", ["", "   "])
def test_an_empty_output_name_is_one_clear_line_and_records_nothing(name, tmp_path, monkeypatch,
                                                                    capsys):
    from impetus_ros.bag.recorder import main
    monkeypatch.chdir(tmp_path)
    rc = main(["impetus-record", "-o", name, "--duration", "0.1"])
    err = capsys.readouterr().err
    one_error_line(rc, err, "-o/--output", "empty")
    assert list(tmp_path.iterdir()) == []
