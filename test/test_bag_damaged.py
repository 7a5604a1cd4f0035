"""impetus-bag on killed, cut-off and foreign files: a clear one-line error or a full recovery."""
import os
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from test_bag_samples import killed_copy, run_cli, small_filesystem, write_bag

from impetus_ros.bag.cli import main


def one_error_line(rc, err, *words):
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("impetus-bag: "), err
    for w in words:
        assert str(w) in lines[0], (w, err)


def counts(bag: Path):
    with Reader(bag) as r:
        seen = sum(1 for _ in r.messages())
        assert seen == r.message_count  # metadata.yaml agrees with the MCAP
        return {c.topic: c.msgcount for c in r.connections}


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    bag = tmp_path_factory.mktemp("samples") / "bag"
    return bag, write_bag(bag)


@pytest.mark.parametrize("cmd", ["info", "plot"])
def test_a_killed_bag_says_run_reindex(sample, tmp_path, cmd, capsys):
    killed = tmp_path / "killed"
    killed_copy(sample[0], killed)
    rc, _, err = run_cli(main, [cmd, killed], capsys)
    one_error_line(rc, err, killed, f"run impetus-bag reindex {killed}")


def test_a_cut_off_mcap_next_to_its_metadata_says_run_reindex(tmp_path, capsys):
    bag = tmp_path / "bag"
    write_bag(bag, n=12)
    mcap = bag / "bag.mcap"
    os.truncate(mcap, mcap.stat().st_size // 2)
    rc, _, err = run_cli(main, ["info", bag], capsys)
    one_error_line(rc, err, bag, f"run impetus-bag reindex {bag}")


def test_info_on_a_missing_bag_names_it(tmp_path, capsys):
    rc, _, err = run_cli(main, ["info", tmp_path / "nothing"], capsys)
    one_error_line(rc, err, tmp_path / "nothing")


def test_reindex_recovers_the_complete_chunks_and_can_be_repeated(sample, tmp_path, capsys):
    killed = tmp_path / "killed"
    kept = killed_copy(sample[0], killed)
    out = tmp_path / "killed_reindexed"
    for _ in range(2):
        rc, stdout, err = run_cli(main, ["reindex", killed], capsys)
        assert rc == 0, err
        assert f"wrote {out}" in stdout
        got = counts(out)
        assert sum(got.values()) == kept and set(got) == {"/blob", "/clock"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["killed", "killed_reindexed"]


def test_reindex_keeps_types_and_qos(sample, tmp_path, capsys):
    killed = tmp_path / "killed"
    killed_copy(sample[0], killed)
    assert run_cli(main, ["reindex", killed], capsys)[0] == 0
    with Reader(sample[0]) as a, Reader(tmp_path / "killed_reindexed") as b:
        def topics(r):
            return {c.topic: (c.msgtype, c.digest, c.ext.offered_qos_profiles) for c in r.connections}
        assert topics(a) == topics(b)


def test_reindex_of_a_complete_bag_says_nothing_needs_doing(sample, capsys):
    bag, total = sample
    before = sorted(p.name for p in bag.parent.iterdir())
    rc, out, err = run_cli(main, ["reindex", bag], capsys)
    assert rc == 0, err
    assert "complete" in out and "nothing to reindex" in out and str(bag) in out
    assert sorted(p.name for p in bag.parent.iterdir()) == before  # nothing written
    assert sum(counts(bag).values()) == total


def test_reindex_rebuilds_a_lost_metadata_yaml_of_a_complete_mcap(tmp_path, capsys):
    bag = tmp_path / "bag"
    total = write_bag(bag, n=12)
    (bag / "metadata.yaml").unlink()
    rc, _, err = run_cli(main, ["reindex", bag], capsys)
    assert rc == 0, err
    assert sum(counts(tmp_path / "bag_reindexed").values()) == total


def test_reindex_of_random_bytes_fails_and_writes_nothing(tmp_path, capsys):
    bag = tmp_path / "noise"
    bag.mkdir()
    (bag / "noise.mcap").write_bytes(os.urandom(300_000))
    rc, out, err = run_cli(main, ["reindex", bag], capsys)
    one_error_line(rc, err, bag / "noise.mcap", "not an MCAP file")
    assert "0 messages" not in out
    assert [p.name for p in tmp_path.iterdir()] == ["noise"]


def test_reindex_of_an_mcap_without_a_complete_chunk_fails_and_writes_nothing(sample, tmp_path,
                                                                             capsys):
    bag = tmp_path / "early"
    bag.mkdir()
    # killed before the first chunk was finished: magic, header and a piece of a chunk
    (bag / "early.mcap").write_bytes((sample[0] / "bag.mcap").read_bytes()[:5000])
    rc, _, err = run_cli(main, ["reindex", bag], capsys)
    one_error_line(rc, err, bag / "early.mcap", "no complete chunk")
    assert [p.name for p in tmp_path.iterdir()] == ["early"]


def test_reindex_on_a_full_disk_fails_clearly_and_leaves_no_partial_output(sample, tmp_path,
                                                                           capsys):
    with small_filesystem(tmp_path / "disk", "3m") as disk:
        killed = disk / "killed"
        killed_copy(sample[0], killed)  # ~2.5 MB: no room for a copy
        rc, _, err = run_cli(main, ["reindex", killed], capsys)
        one_error_line(rc, err, disk / "killed_reindexed", "No space left on device")
        assert [p.name for p in disk.iterdir()] == ["killed"]


def test_metadata_without_data_or_with_broken_yaml_is_one_line(tmp_path, capsys):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n")
    rc, _, err = run_cli(main, ["info", bag], capsys)
    one_error_line(rc, err, bag, "no .mcap file")  # not "run reindex": it has nothing to recover
    (bag / "x.mcap").write_bytes(b"")
    (bag / "metadata.yaml").write_text("a: [\n b")
    rc, _, err = run_cli(main, ["info", bag], capsys)
    one_error_line(rc, err, bag, "cannot be read")


def test_plot_of_a_bag_without_poses_says_so(sample, tmp_path, capsys):
    bag, _ = sample  # /blob and /clock only: no message may be decoded as a PoseArray
    rc, _, err = run_cli(main, ["plot", bag, "--out", str(tmp_path)], capsys)
    one_error_line(rc, err, "no /particles/poses or /particles/cloud messages to plot")


def test_plot_refuses_times_no_pose_is_near_and_an_out_that_is_a_file(tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from impetus_ros.wire.pose_array import pose_array
    bag = tmp_path / "poses"
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/particles/poses", "geometry_msgs/msg/PoseArray", typestore=store)
        for i in range(3):
            x = np.zeros((4, 3)) + i
            q = np.tile([0.0, 0.0, 0.0, 1.0], (4, 1))
            w.write(c, i * 10**8, bytes(pose_array((0, i * 10**8), "world", x, q)))
    rc, _, err = run_cli(main, ["plot", bag, "--out", str(tmp_path), "--times", "nan", "1e300"], capsys)
    one_error_line(rc, err, "--times nan 1e+300 outside the recording")
    (tmp_path / "file").write_text("")
    rc, _, err = run_cli(main, ["plot", bag, "--out", str(tmp_path / "file")], capsys)
    one_error_line(rc, err, "not a directory")
    rc, _, err = run_cli(main, ["plot", bag, "--out", str(tmp_path / "png"), "--times", "0.1"], capsys)
    assert rc == 0 and (tmp_path / "png" / "preview.png").is_file(), err
