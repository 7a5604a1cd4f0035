"""A command on a machine without a GPU starts quietly: no Warp banner, no CUDA-driver notice, no
"Module ... load" line per kernel module; IMPETUS_VERBOSE=1 or --verbose shows them. Before the
scene's kernels load it says that they compile once (the first start-up of a big scene waits)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from impetus_ros.warp_setup import SCENE_KERNELS_NOTICE

SIM = Path(sys.executable).with_name("impetus-sim")
TINY = """
world: {dt: 5.0e-4, device: cpu}
particles:
  - block: {lower: [-0.02, -0.02, 0.02], upper: [0.02, 0.02, 0.06], radius: 0.01, spacing: 0.02}
planes:
  - {normal: [0, 0, 1], offset: 0.0}
"""


def run_sim(tmp_path, *extra, verbose_env=None):
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY)
    env = {k: v for k, v in os.environ.items() if k != "IMPETUS_VERBOSE"}
    if verbose_env is not None:
        env["IMPETUS_VERBOSE"] = verbose_env
    done = subprocess.run([str(SIM), "--scene", str(scene), "--steps", "5", "--device", "cpu",
                           *extra], capture_output=True, text=True, env=env, timeout=240)
    assert done.returncode == 0, done.stderr
    return done.stdout + done.stderr


def driver_missing() -> bool:
    """The CUDA-driver notice is printed only where no driver loads."""
    import ctypes
    for name in ("libcuda.so", "libcuda.so.1"):
        try:
            ctypes.CDLL(name)
            return False
        except OSError:
            pass
    return True


def module_lines(text):
    return [line for line in text.splitlines() if line.startswith("Module ") and " load " in line]


def test_quiet_by_default(tmp_path):
    out = run_sim(tmp_path)
    assert module_lines(out) == []
    assert "CUDA warning" not in out and "Warp 1.19" not in out
    assert "particle-steps/s" in out


@pytest.mark.parametrize("switch", ["env", "flag"])
def test_verbose_on_request(tmp_path, switch):
    out = run_sim(tmp_path, verbose_env="1") if switch == "env" else run_sim(tmp_path, "--verbose")
    assert len(module_lines(out)) >= 3
    if driver_missing():
        assert "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver" in out


def test_the_kernel_notice_comes_before_the_run(tmp_path):
    out = run_sim(tmp_path)
    lines = out.splitlines()
    assert SCENE_KERNELS_NOTICE in lines
    assert lines.index(SCENE_KERNELS_NOTICE) < next(i for i, s in enumerate(lines)
                                                    if "steps in" in s)


def test_the_python_api_starts_quietly_too_unless_warp_was_started_before(tmp_path):
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY)
    env = {k: v for k, v in os.environ.items() if k != "IMPETUS_VERBOSE"}
    program = ("from impetus_ros.physics import World\n"
               f"w = World.from_scene({str(scene)!r}, device='cpu')\nw.step(2)\nprint('stepped', w.count)\n")
    quiet = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, env=env, timeout=240)
    assert quiet.returncode == 0, quiet.stderr
    out = quiet.stdout + quiet.stderr
    assert "stepped" in out and module_lines(out) == [] and "Warp 1.19" not in out
    # a program that started Warp its own way keeps its settings: the banner and the module lines
    own = "import warp as wp\nwp.config.log_level = wp.LOG_INFO\nwp.init()\n" + program
    loud = subprocess.run([sys.executable, "-c", own], capture_output=True, text=True, env=env, timeout=240)
    assert loud.returncode == 0, loud.stderr
    assert "Warp 1.19" in loud.stdout + loud.stderr and module_lines(loud.stdout + loud.stderr)
    # one that only set Warp's log level keeps it
    level = ("import warp as wp\nwp.config.log_level = wp.LOG_DEBUG\n" + program
             + "print('level', wp.config.log_level)\n")
    kept = subprocess.run([sys.executable, "-c", level], capture_output=True, text=True, env=env, timeout=240)
    assert kept.returncode == 0 and "level 10" in kept.stdout, kept.stderr
