"""Reading a scene, or refusing one, starts no Warp: a bad file costs no engine start-up."""
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_reading_and_refusing_a_scene_starts_no_warp():
    code = ("import sys\n"
            "from impetus_ros.physics import SceneError, load_scene\n"
            "load_scene('config/default.yaml')\n"
            "load_scene('config/scoop.yaml')  # colliders, meshes\n"
            "load_scene('config/bodies.yaml')\n"
            "try:\n    load_scene({'particles': [{'radius': -1}]})\nexcept SceneError:\n    pass\n"
            "print('warp' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
