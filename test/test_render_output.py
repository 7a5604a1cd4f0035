"""impetus-bag render where the movie cannot be written: the output is checked before any frame is
rendered, a failure while writing (a full disk) is one line naming the output and the reason, and
nothing half-written is left (an earlier movie of that name survives). Also where the movie goes
by default: beside the bag, not inside it."""
import os

import pytest
from test_bag_samples import fill, small_filesystem
from test_render_bag import write_run

from impetus_ros.bag import render as bag_render
from impetus_ros.bag.cli import main

SMALL = ["--fps", "5", "--size", "96x64", "--quiet"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_run(tmp_path_factory.mktemp("render_output") / "run", seconds=0.4)


def no_rendering(monkeypatch):
    """Fail the test if a frame is rendered: the output must be refused before that work."""
    def refuse(*args, **kwargs):
        raise AssertionError("rendered frames for an output that cannot be written")
    monkeypatch.setattr(bag_render, "scene_frames", refuse)


def one_line(rc, capfd, *words):
    """Exit 2 and exactly one line on stderr (ffmpeg's and Python's output included)."""
    out, err = capfd.readouterr()
    assert rc == 2, (out, err)
    assert "Traceback" not in err and "FFMPEG" not in err and "Broken pipe" not in err, err
    # Warp's start-up line on a machine without CUDA is not render's to give
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("Warp CUDA warning")]
    assert len(lines) == 1, err
    for w in words:
        assert str(w) in lines[0], (w, err)
    return lines[0]


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_a_disk_that_fills_up_while_writing_is_one_line_and_keeps_the_old_movie(run, tmp_path,
                                                                                suffix, capfd):
    with small_filesystem(tmp_path / "disk", "256k") as disk:
        movie = disk / f"movie{suffix}"
        movie.write_bytes(b"an earlier movie")
        fill(disk)
        rc = main(["render", str(run), "-o", str(movie), *SMALL])
        one_line(rc, capfd, f"cannot write {movie}: No space left on device")
        assert sorted(p.name for p in disk.iterdir()) == ["filler", movie.name]
        assert movie.read_bytes() == b"an earlier movie"


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_a_read_only_directory_is_refused_before_rendering(run, tmp_path, suffix, capfd,
                                                           monkeypatch):
    with small_filesystem(tmp_path / "ro", "64k", read_only=True) as ro:
        no_rendering(monkeypatch)
        movie = ro / f"movie{suffix}"
        rc = main(["render", str(run), "-o", str(movie), *SMALL])
        one_line(rc, capfd, f"cannot write {movie}", "Read-only file system")
        assert list(ro.iterdir()) == []


@pytest.mark.parametrize("where, words", [
    ("under_a_file", ["Not a directory"]),
    ("missing_directory", ["no such directory"]),
    ("a_directory", ["is a directory"]),
    ("sys", ["Permission denied"]),
    ("proc", ["cannot create a file in /proc"]),
    ("a_pipe", ["not a regular file"]),
    ("a_directory_of_no_movie_type", ["is a directory"]),
    ("a_device", ["not a regular file"]),
])
def test_an_output_that_cannot_be_written_is_refused_before_rendering(run, tmp_path, where, words,
                                                                      capfd, monkeypatch):
    """Cases that need no mount: a path under a regular file, a directory that is not there, an
    existing directory, /sys and /proc (read-only to root too), a named pipe."""
    no_rendering(monkeypatch)
    (tmp_path / "file").write_text("not a directory")
    (tmp_path / "dir.mp4").mkdir()
    (tmp_path / "out").mkdir()
    os.mkfifo(tmp_path / "pipe.mp4")
    movie = {"under_a_file": tmp_path / "file" / "movie.mp4",
             "missing_directory": tmp_path / "nowhere" / "movie.mp4",
             "a_directory": tmp_path / "dir.mp4",
             "sys": "/sys/impetus_render_test.mp4",
             "proc": "/proc/impetus_render_test.gif",
             "a_pipe": tmp_path / "pipe.mp4",
             "a_directory_of_no_movie_type": tmp_path / "out",
             "a_device": "/dev/null"}[where]
    before = sorted(p.name for p in tmp_path.iterdir())
    rc = main(["render", str(run), "-o", str(movie), *SMALL])
    one_line(rc, capfd, f"cannot write {movie}", *words)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_finished_movie_leaves_no_partial_file(run, tmp_path, capfd):
    movie = tmp_path / "movie.mp4"
    movie.write_bytes(b"an earlier movie")
    assert main(["render", str(run), "-o", str(movie), *SMALL]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["movie.mp4"]
    assert movie.stat().st_size > 1000 and movie.read_bytes()[4:8] == b"ftyp"


def test_the_movie_goes_beside_the_bag_by_default_and_says_where(tmp_path, capfd):
    bag = write_run(tmp_path / "run", seconds=0.2)
    inside = sorted(p.name for p in bag.iterdir())
    assert main(["render", str(bag), *SMALL]) == 0
    beside = tmp_path / "run.mp4"
    assert beside.is_file() and beside.stat().st_size > 1000
    assert sorted(p.name for p in bag.iterdir()) == inside
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "run.mp4"]
    assert f"wrote {beside}:" in capfd.readouterr().out
