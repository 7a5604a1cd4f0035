"""Sample bags, a small filesystem that fills up, and a CLI runner for the bag tests.

The samples are written with rosbags' own Writer, so the tests of impetus-bag do not depend on
impetus-record. The one test here checks that a "killed" sample is what the others assume.
"""
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
BLOB = "std_msgs/msg/UInt8MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"


def write_bag(path: Path, n: int = 40, size: int = 100_000) -> int:
    """A properly closed rosbag2 v9 MCAP bag: n blobs of `size` bytes (~4 MiB, 4 chunks of ~1 MiB)
    interleaved with n /clock messages. Returns the message count."""
    t = TYPESTORE.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        blob = w.add_connection("/blob", BLOB, typestore=TYPESTORE)
        clock = w.add_connection("/clock", CLOCK, typestore=TYPESTORE)
        for i in range(n):
            stamp = 1_700_000_000_000_000_000 + i * 10_000_000
            msg = t[BLOB](layout=t["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                          data=np.full(size, i % 256, dtype=np.uint8))
            w.write(blob, stamp, TYPESTORE.serialize_cdr(msg, BLOB))
            now = t["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9)
            # 1 ms after its blob: every stamp distinct, so a time tells which chunk holds it
            w.write(clock, stamp + 1_000_000, TYPESTORE.serialize_cdr(t[CLOCK](clock=now), CLOCK))
    return 2 * n


def killed_copy(bag: Path, dst: Path) -> int:
    """What SIGKILL leaves of `bag`: no metadata.yaml, the MCAP cut in the middle of its third
    chunk. Returns how many messages the two complete chunks hold."""
    from mcap.reader import make_reader

    src = next(bag.glob("*.mcap"))
    with src.open("rb") as f:
        reader = make_reader(f)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        kept_until = chunks[1].message_end_time
        kept = sum(1 for _, _, m in reader.iter_messages() if m.log_time <= kept_until)
    cut = chunks[2].chunk_start_offset + chunks[2].chunk_length // 2
    dst.mkdir(parents=True)
    (dst / f"{dst.name}.mcap").write_bytes(src.read_bytes()[:cut])
    return kept


@contextmanager
def small_filesystem(path: Path, size: str, read_only: bool = False):
    """A tmpfs of `size` mounted at `path`: a real filesystem that fills up (ENOSPC), or refuses
    every write (`read_only`). Skips the test where mounting is not allowed (not root), so a fresh
    CI machine still passes."""
    path.mkdir(parents=True)
    options = f"ro,size={size}" if read_only else f"size={size}"
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                           capture_output=True, text=True)
    except FileNotFoundError:
        pytest.skip("a small full filesystem needs the mount command")
    if r.returncode:
        pytest.skip(f"a small full filesystem needs mount privileges: {r.stderr.strip()}")
    try:
        yield path
    finally:
        if subprocess.run(["umount", str(path)], capture_output=True).returncode:
            subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill(path: Path) -> None:
    """Write zeros into `path` until its filesystem is full."""
    with (path / "filler").open("wb", buffering=0) as f:
        try:
            while True:
                f.write(bytes(64 << 10))
        except OSError:
            pass
        try:
            while True:
                f.write(bytes(512))
        except OSError:
            pass


def run_cli(main, argv, capsys):
    """(exit code, stdout, stderr) of a console entry point run in this process."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def run_module(module, *args, timeout=60):
    """(exit code, stdout, stderr) of `python -m module args` in a fresh process."""
    r = subprocess.run([sys.executable, "-m", module, *map(str, args)], capture_output=True,
                       text=True, timeout=timeout)
    return r.returncode, r.stdout, r.stderr


def test_a_killed_sample_has_no_metadata_and_a_cut_mcap(tmp_path):
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader

    total = write_bag(tmp_path / "bag")
    kept = killed_copy(tmp_path / "bag", tmp_path / "killed")
    assert 0 < kept < total
    assert not (tmp_path / "killed" / "metadata.yaml").exists()
    with pytest.raises(McapError):  # the cut-off end
        for _ in StreamReader(str(tmp_path / "killed" / "killed.mcap")).records:
            pass
