"""impetus-sim as a user runs it: --out goes exactly where it says or is refused before the run,
and Ctrl-C stops it with what ran so far instead of a traceback."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

SCENE = str(Path(__file__).parent / "scenes" / "small_box.yaml")
CLI = [sys.executable, "-m", "impetus_ros.physics.cli", "--scene", SCENE]


def errors(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("impetus-sim:")]


def test_out_is_written_at_exactly_the_path_given(tmp_path):
    out = tmp_path / "final"  # no .npz suffix: numpy would add one
    r = subprocess.run(CLI + ["--steps", "5", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and not (tmp_path / "final.npz").exists()
    assert np.load(out)["position"].shape == (49, 3)
    assert float(np.load(out)["time"]) == pytest.approx(5 * 5e-4)  # --steps 5 is 5 steps in all
    r = subprocess.run(CLI + ["--steps", "5", "--out", ""], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and errors(r.stderr) == ["impetus-sim: --out needs a file name"]


def test_out_to_a_directory_or_a_device_is_refused_before_the_run(tmp_path):
    for bad in (str(tmp_path), "/dev/full"):
        t0 = time.monotonic()
        r = subprocess.run(CLI + ["--steps", "100000000", "--out", bad], capture_output=True,
                           text=True, timeout=60)
        assert r.returncode == 2 and time.monotonic() - t0 < 30
        assert errors(r.stderr) == [f"impetus-sim: cannot write {bad}: not a regular file (a directory or a device)"]
    assert not Path(str(tmp_path) + ".npz").exists()


def test_ctrl_c_reports_what_ran_and_exits_130(tmp_path):
    out = tmp_path / "partial.npz"
    p = subprocess.Popen(CLI + ["--steps", "100000000", "--out", str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    first = []
    for line in p.stdout:  # the World is built (kernels loaded) once it names its stages
        first.append(line)
        if line.startswith("scene "):
            break
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    stdout = "".join(first) + stdout
    assert p.returncode == 130, stderr[-2000:]
    assert "Traceback" not in stderr
    [line] = errors(stderr)
    assert line.startswith("impetus-sim: interrupted after ") and line.endswith(" of 100000000 steps")
    assert " steps in " in stdout and out.is_file()
