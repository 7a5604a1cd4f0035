"""Where every particle has the same radius and masses the step kernel takes them as launch
arguments instead of reading each neighbour's row (Variant.uniform): the same step, bit for bit,
as the kernel that reads the rows; never where the rows differ."""
import numpy as np

from impetus_ros.bench.peers import bed_rate as br
from impetus_ros.physics import World
from impetus_ros.physics.solver import Solver


def stirred_bed():
    """A small stirred bed: Hertz-Mindlin friction and rolling resistance, walls, a moving
    sphere collider and the neighbour list."""
    b = br.bed(1200, "stirred", br.DT, 64, 0.0)
    w = World.from_scene(br.ours_scene(b, "cpu"))
    w.set_collider_pose("stirrer", b.stirrer_start(b.positions), velocity=b.stirrer.velocity,
                        angular_velocity=(0, 0, 0))
    return w


def run(world, steps=192):
    world.step(steps)
    s = world.state()
    return {k: s[k].tobytes() for k in ("position", "velocity", "angular_velocity")}


def test_the_uniform_kernel_steps_as_the_one_that_reads_every_row(monkeypatch):
    fast = stirred_bed()
    assert fast.solver.variant().uniform
    got = run(fast)
    assert fast.stats()["contacts"] > 1000 and fast.stats()["neighbour_rebuilds"] > 1
    monkeypatch.setattr(Solver, "uniform_grain", lambda self: None)
    rows = stirred_bed()
    assert not rows.solver.variant().uniform
    assert run(rows) == got


def test_different_grains_and_bodies_read_their_rows():
    sc = {"world": {"device": "cpu", "solver": "dem"},
          "particles": [{"position": [0, 0, 0.01], "radius": 0.01},
                        {"position": [0, 0, 0.031], "radius": 0.011}]}
    assert not World.from_scene(sc).solver.variant().uniform
    sc["particles"][1]["radius"] = 0.01
    assert World.from_scene(sc).solver.variant().uniform
    assert not World.from_scene("config/bodies.yaml", device="cpu").solver.variant().uniform


def test_a_saved_world_with_rows_of_its_own_is_stepped_with_them(tmp_path):
    """A saved world whose constants are not all one (written by hand here) loads into a scene
    whose grains are: the loaded rows, not the scene's one grain, are what it steps with."""
    w = stirred_bed()
    w.step(64)
    path = w.save_state(tmp_path / "bed.npz")
    with np.load(path) as z:
        entries = dict(z)
    heavy = entries["device/inv_mass"].copy()
    heavy[: len(heavy) // 2] *= 0.25  # half the grains four times heavier
    entries["device/inv_mass"] = heavy
    np.savez(tmp_path / "heavy.npz", **entries)
    same, changed = World.from_state(path), World.from_state(tmp_path / "heavy.npz")
    assert same.solver.variant().uniform and not changed.solver.variant().uniform
    assert run(same, 64)["velocity"] != run(changed, 64)["velocity"]
