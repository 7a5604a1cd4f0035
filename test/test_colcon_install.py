"""The ros2-run layout, for real: colcon build into a temporary workspace, source its setup.bash,
resolve the executable through ament_index, run it as a process, receive its topics, SIGINT it."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import PoseArray
from rosgraph_msgs.msg import Clock

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def copy_sources(dst: Path):
    """The package as a fresh clone has it (tracked + untracked-not-ignored files)."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        if (REPO / f).is_file():
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / f, dst / f)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    copy_sources(ws / "src" / "impetus_ros")
    env = dict(os.environ, PATH=f"{BIN}:{os.environ['PATH']}")
    r = subprocess.run(["colcon", "build", "--base-paths", "src"], cwd=ws, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return ws


def sourced(ws: Path, command: str, **kw):
    env = dict(os.environ, PATH=f"{BIN}:{os.environ['PATH']}")
    return subprocess.Popen(["bash", "-c", f"source {ws}/install/setup.bash && {command}"],
                            cwd=ws, env=env, **kw)


def test_colcon_install_layout(workspace):
    p = sourced(workspace, "python -c \"from ament_index_python.packages import get_package_prefix,"
                           " get_package_share_directory as s; print(get_package_prefix('impetus_ros'));"
                           " print(s('impetus_ros'))\"", stdout=subprocess.PIPE, text=True)
    prefix, share = p.communicate(timeout=60)[0].split()
    assert Path(prefix) == workspace / "install" / "impetus_ros"
    assert os.access(Path(prefix) / "lib" / "impetus_ros" / "sim_node", os.X_OK)
    assert (Path(share) / "config" / "default.yaml").is_file()
    assert (Path(share) / "launch" / "sim.launch.py").is_file()
    assert (Path(share) / "package.xml").is_file()


def test_installed_sim_node_publishes_and_exits_cleanly_on_sigint(workspace):
    scene = REPO / "test" / "scenes" / "small_box.yaml"
    # exec: the node becomes the bash process, so SIGINT goes to it directly (as ros2 run does)
    resolve = ("exec \"$(python -c \"from ament_index_python.packages import get_package_prefix as p;"
               " print(p('impetus_ros'))\")/lib/impetus_ros/sim_node\"")
    proc = sourced(workspace, f"{resolve} --ros-args -p scene:={scene} -p device:=cpu",
                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("colcon_test_listener")
    poses, clocks = [], []
    node.create_subscription(PoseArray, "particles/poses", poses.append, 10)
    node.create_subscription(Clock, "/clock", clocks.append, 10)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not (poses and clocks) and proc.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.1)
        said = proc.stdout.read() if proc.poll() is not None else ""
        assert poses and clocks, f"no topics from the installed node; it said:\n{said}"
        assert len(poses[-1].poses) == 49 and poses[-1].header.frame_id == "world"
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
        assert "Traceback" not in out
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.try_shutdown()
