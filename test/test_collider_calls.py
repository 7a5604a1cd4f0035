"""Where the step kernel's collider code goes: out of line for a shaped tool over a bed, inlined for
a bed on collider walls and for spheres alone; the same physics either way (bit for bit on the
CPU)."""
import re

import numpy as np
import pytest

from impetus_ros.physics.collider_calls import AUTO, OUT_OF_LINE_BELOW, SMALL_KIND, near_fraction, resolve
from impetus_ros.physics import World
from impetus_ros.physics.stepper import LaunchSettings

R = 0.005


def bed(colliders, planes=True, n_side=12, layers=4, precision="float32", lift=0.0, vz=0.0):
    """A jittered block of n_side^2 x layers grains on the floor z = 0 (``lift`` above it, falling
    at ``vz``)."""
    rng = np.random.default_rng(5)
    g = np.indices((n_side, n_side, layers)).reshape(3, -1).T * 2.05 * R + R * 0.99  # resting on z = 0
    x = g + rng.uniform(-0.02 * R, 0.02 * R, g.shape) + [0.0, 0.0, lift]
    scene = {"world": {"dt": 2e-5, "solver": "dem", "gravity": [0.0, 0.0, -9.81], "precision": precision},
             "material": {"model": "hertz_mindlin", "youngs_modulus": 1e7, "poisson_ratio": 0.3,
                          "restitution": 0.5, "friction": 0.5, "rolling_friction": 0.05, "density": 2600.0},
             "particles": [{"position": p.tolist(), "radius": R, "velocity": [0.0, 0.0, vz]} for p in x],
             "colliders": colliders}
    if planes:
        scene["planes"] = [{"normal": [0, 0, 1]}]
    return scene


TOOL = {"name": "tool", "shape": {"sphere": {"radius": 2 * R}}, "position": [0.06, 0.06, 0.06],
        "mode": "kinematic"}
WIDTH = 12 * 2.05 * R + 2 * R
FLOOR = {"name": "floor", "shape": {"box": {"size": [WIDTH + 0.02, WIDTH + 0.02, 0.02]}},
         "position": [0.5 * WIDTH, 0.5 * WIDTH, -0.01], "mode": "static"}


BLADE = {"name": "blade", "shape": {"box": {"size": [0.04, 0.01, 0.02]}}, "position": [0.06, 0.06, 0.08],
         "mode": "kinematic"}


def test_auto_calls_a_shaped_tool_out_of_line_and_inlines_collider_walls_and_spheres(make_world):
    blade = make_world(bed([BLADE, TOOL]))
    assert blade.solver.colliders_out_of_line(blade.stepper.a) is True  # it touches none yet
    sphere = make_world(bed([TOOL]))  # as few near, but a sphere's code alone is cheaper inlined
    assert sphere.solver.colliders_out_of_line(sphere.stepper.a) is False
    floor = make_world(bed([FLOOR, BLADE], planes=False))
    assert floor.solver.colliders_out_of_line(floor.stepper.a) is False  # a layer rests on it
    fixed = make_world(bed([FLOOR, TOOL], planes=False), launch=LaunchSettings(colliders_out_of_line=True))
    assert fixed.solver.colliders_out_of_line(fixed.stepper.a) is True


def test_a_tool_a_few_percent_of_the_grains_are_near_is_inlined(make_world):
    # the blade lowered into the top two layers: 3.5% of the grains are near it
    low = dict(BLADE, position=[0.06, 0.0605, 0.0357])
    w = make_world(bed([low]))
    fraction = near_fraction(w.stepper.a.x, w.model.constants.radius, w.model.colliders, w.model.precision)
    assert OUT_OF_LINE_BELOW < fraction < 2 * OUT_OF_LINE_BELOW  # docs/physics.md: "fewer than 2%"
    assert w.solver.colliders_out_of_line(w.stepper.a) is False


def test_a_setting_that_is_not_true_false_or_auto_is_refused():
    for bad in ("false", "Auto", "inline", None, 0, 1.0):
        with pytest.raises(ValueError, match="colliders_out_of_line"):
            LaunchSettings(colliders_out_of_line=bad)


def test_resolve_keeps_a_setting_and_asks_the_fraction_only_where_it_decides():
    def never():
        raise AssertionError("asked")
    assert resolve(True, never, ("box",)) is True and resolve(False, never, ("box",)) is False
    assert resolve(AUTO, never, (SMALL_KIND,)) is False and resolve(AUTO, never, ()) is False
    assert resolve(AUTO, lambda: 0.0, (SMALL_KIND, "mesh")) is True
    assert resolve(AUTO, lambda: OUT_OF_LINE_BELOW, ("box",)) is False
    assert LaunchSettings().colliders_out_of_line == AUTO


def test_the_near_fraction_is_the_box_and_sphere_test_of_each_collider(make_world):
    slab = {"name": "slab", "shape": {"box": {"size": [0.03, 0.02, 0.01]}}, "position": [0.02, 0.03, 0.012],
            "mode": "kinematic"}
    w = make_world(bed([TOOL, slab], precision="float64"))
    x = w.stepper.a.x.numpy()
    r = w.model.constants.radius.numpy()
    near = np.zeros(len(x), dtype=bool)
    shapes = (((0.06, 0.06, 0.06), np.full(3, 2 * R)), ((0.02, 0.03, 0.012), np.array([0.015, 0.01, 0.005])))
    for centre, half in shapes:
        rel = x - np.asarray(centre)
        bound = 2 * R if half[0] == 2 * R else np.linalg.norm(half)  # a sphere's box is its bound's
        near |= np.all(np.abs(rel) < half + r[:, None], axis=1) & (np.linalg.norm(rel, axis=1) < bound + r)
    assert near.sum() > 10  # the slab sits among the grains
    got = near_fraction(w.stepper.a.x, w.model.constants.radius, w.model.colliders, w.model.precision)
    assert got == pytest.approx(near.mean(), abs=0.5 / len(x))


def test_both_placements_step_the_same_physics(make_world, device):
    def run(out_of_line):
        w = make_world(bed([FLOOR, TOOL], planes=False), launch=LaunchSettings(colliders_out_of_line=out_of_line))
        w.set_collider_pose("tool", (0.06, 0.06, 0.045), velocity=(0.3, 0.0, -0.4), angular_velocity=(0.0, 0.0, 20.0))
        for _ in range(4):
            w.step(50)
        return w.positions(), w.velocities(), np.asarray(w.collider_wrench("tool")[0])
    inline, out = run(False), run(True)
    assert np.abs(inline[2]).max() > 0.0  # the tool is in the grains
    if device == "cpu":
        for a, b in zip(inline, out):
            np.testing.assert_array_equal(a, b)
    else:  # CUDA rounds the two codes' multiply-adds differently: the runs part by round-off only
        np.testing.assert_allclose(inline[0], out[0], atol=0.002 * R)
        np.testing.assert_allclose(inline[1], out[1], atol=1e-3)
        np.testing.assert_allclose(inline[2], out[2], rtol=0.02, atol=1e-4)



def test_the_setting_reaches_the_generated_kernel(make_world):
    from test_precision_stages import generated_source  # the C++ Warp generated for a world
    for out_of_line in (True, False):
        w = make_world(bed([FLOOR, TOOL], planes=False), launch=LaunchSettings(colliders_out_of_line=out_of_line))
        w.step(1)
        code = generated_source(w)
        for called in ("make_step_kernel__locals__collider_contacts", "make_step_kernel__locals__hard_stop"):
            assert called in code
            # the CPU's C++ reads "WP_NOINLINE <type> f(", CUDA's "WP_NOINLINE CUDA_CALLABLE <type> f("
            assert bool(re.search(r"WP_NOINLINE (CUDA_CALLABLE )?[\w:<>, ]+ " + called, code)) is out_of_line


def test_a_loaded_world_runs_the_kernel_of_the_world_that_saved_it(make_world, tmp_path):
    # built with none near the floor (out of line), saved once a layer lies on it: loaded, the
    # scene of the saved world has that layer near it, yet the loaded world keeps the choice
    w = make_world(bed([FLOOR], planes=False, n_side=8, layers=2, lift=0.2 * R, vz=-0.5))
    assert w.solver.colliders_out_of_line(w.stepper.a) is True
    w.step(200)  # the bottom layer has landed: pressed into the floor
    assert near_fraction(w.stepper.a.x, w.model.constants.radius, w.model.colliders, w.model.precision) > 0.3
    loaded = World.from_state(w.save_state(tmp_path / "w.npz"), device=w.device)
    assert loaded.solver.colliders_out_of_line(loaded.stepper.a) is True
    for a in (w, loaded):
        a.step(20)
    np.testing.assert_array_equal(loaded.positions(), w.positions())
    built = make_world(loaded.scene)  # the same grains as a new scene: its own choice
    assert built.solver.colliders_out_of_line(built.stepper.a) is False


def test_the_wheel_scene_inlines_and_its_bed_is_a_fifth_near_its_walls(make_world):
    # the scene this choice was made for: its bed lies on collider walls and floor
    from pathlib import Path
    from impetus_ros.physics import load_scene
    w = make_world(load_scene(Path(__file__).resolve().parents[1] / "config" / "wheel_on_sand.yaml"))
    fraction = near_fraction(w.stepper.a.x, w.model.constants.radius, w.model.colliders, w.model.precision)
    assert 0.15 < fraction < 0.25  # docs/physics.md: 20%
    assert w.solver.colliders_out_of_line(w.stepper.a) is False
