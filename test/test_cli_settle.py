"""impetus-sim --settle --save as a user runs it: it stops when the bed is at rest (or at
--max-seconds) and says which, the file is a saved world a scene starts from, and a --save that
cannot be written is refused before anything is settled."""
import subprocess
import sys

from impetus_ros.physics import World

CLI = [sys.executable, "-m", "impetus_ros.physics.cli"]
SCENE = """world: {dt: 2.0e-4, device: cpu}
material: {stiffness: 3.0e3, restitution: 0.3, friction: 0.5, rolling_friction: 0.1}
planes: [{normal: [0, 0, 1]}, {normal: [1, 0, 0], offset: 0.03}, {normal: [-1, 0, 0], offset: 0.03},
         {normal: [0, 1, 0], offset: 0.03}, {normal: [0, -1, 0], offset: 0.03}]
particles:
  - block: {lower: [-0.03, -0.03, 0.0], upper: [0.03, 0.03, 0.03], radius: 0.005, jitter: 0.3}
"""


def run(args, cwd):
    return subprocess.run(CLI + args, capture_output=True, text=True, timeout=300, cwd=cwd)


def test_settle_stops_at_rest_and_saves_a_world_a_scene_starts_from(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENE)
    r = run(["--scene", "s.yaml", "--settle", "--until-kinetic-energy", "1e-7", "--max-seconds", "5",
             "--save", "bed.npz"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "at rest: kinetic energy" in r.stdout and "world saved to" in r.stdout
    bed = World.from_state(tmp_path / "bed.npz")
    assert 0 < bed.time < 5 and bed.stats()["kinetic_energy"] / bed.count < 1e-7
    run_scene = SCENE.replace("world: {dt: 2.0e-4, device: cpu}",
                              "world: {dt: 2.0e-4, device: cpu, initial_state: bed.npz}")
    (tmp_path / "r.yaml").write_text(run_scene.split("particles:")[0])
    r = run(["--scene", "r.yaml", "--steps", "10"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"state from {tmp_path / 'bed.npz'}" in r.stdout


def test_settle_says_when_time_ran_out(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENE)
    r = run(["--scene", "s.yaml", "--settle", "--until-kinetic-energy", "0", "--max-seconds", "0.02",
             "--save", "bed.npz"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "--max-seconds 0.02 reached: kinetic energy still" in r.stdout
    assert abs(World.from_state(tmp_path / "bed.npz").time - 0.02) < 1e-12


def test_a_save_that_cannot_be_written_is_refused_before_settling(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENE)
    for bad, why in (("missing/bed.npz", "no such directory"), (".", "not a regular file")):
        r = run(["--scene", "s.yaml", "--settle", "--save", bad], tmp_path)
        assert r.returncode == 2 and why in r.stderr and "settling" not in r.stdout, (r.stdout, r.stderr)
    r = run(["--scene", "s.yaml", "--steps", "5", "--max-seconds", "3"], tmp_path)
    assert r.returncode == 2 and "go with --settle" in r.stderr


def test_save_may_not_write_over_the_scene_or_out(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENE)
    r = run(["--scene", "s.yaml", "--settle", "--save", "s.yaml"], tmp_path)
    assert r.returncode == 2 and "is also --scene" in r.stderr
    assert (tmp_path / "s.yaml").read_text() == SCENE
    r = run(["--scene", "s.yaml", "--steps", "3", "--out", "b.npz", "--save", "b.npz"], tmp_path)
    assert r.returncode == 2 and "is also --out" in r.stderr
    r = run(["--scene", "s.yaml", "--settle", "--steps", "3"], tmp_path)
    assert r.returncode == 2 and "--steps does not go with --settle" in r.stderr


def test_a_bed_that_does_not_fit_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENE)
    settled = run(["--scene", "s.yaml", "--settle", "--max-seconds", "0.01", "--save", "bed.npz"], tmp_path)
    assert settled.returncode == 0, settled.stderr
    bad = SCENE.replace("stiffness: 3.0e3", "stiffness: 5.0e3").replace(
        "world: {dt: 2.0e-4, device: cpu}", "world: {dt: 2.0e-4, device: cpu, initial_state: bed.npz}")
    (tmp_path / "r.yaml").write_text(bad.split("particles:")[0])
    r = run(["--scene", "r.yaml", "--steps", "3"], tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "material.stiffness: 5000 differs from the saved world's 3000" in r.stderr
