"""impetus-sim counts the bodies' spheres in its particle-steps/s: they are particles to every
contact pass."""
import re
import subprocess
import sys

import pytest
import yaml

SCENE = {
    "world": {"dt": 1e-3, "device": "cpu"},
    "material": {"stiffness": 2e3},
    "particles": [{"block": {"lower": [-0.05, -0.05, 0.0], "upper": [0.05, 0.05, 0.02],
                             "radius": 0.01, "spacing": 0.021}}],  # 4 x 4 x 1 grains
    "bodies": [{"box": {"size": [0.10, 0.06, 0.04], "sphere_radius": 0.01},  # 30 spheres
                "count": 2,
                "grid": {"lower": [-0.1, 0, 0.2], "upper": [0.1, 0, 0.3]}}],
    "planes": [{"normal": [0, 0, 1]}],
}


def test_particle_steps_count_the_body_spheres(tmp_path):
    path = tmp_path / "bodies.yaml"
    path.write_text(yaml.safe_dump(SCENE))
    r = subprocess.run([sys.executable, "-m", "impetus_ros.physics.cli", "--scene", str(path),
                        "--steps", "20"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "scene " + str(path) + ": 16 particles and 2 bodies (60 spheres) on cpu" in r.stdout
    m = re.search(r": ([0-9.]+) steps/s, ([0-9.e+]+) particle-steps/s "
                  r"\(16 particles \+ 60 body spheres\), ", r.stdout)
    assert m, r.stdout
    steps_per_s, particle_steps = float(m[1]), float(m[2])
    assert particle_steps == pytest.approx(steps_per_s * 76, rel=0.01)  # printed to 3 digits
