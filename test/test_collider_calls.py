"""Where the step kernel's collider code goes: inlined unless the launch settings ask for it out of
line, or a loaded world was saved so; the same physics either way (bit for bit on the CPU)."""
import numpy as np
import pytest

from impetus_ros.physics.collider_calls import AUTO, resolve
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


def test_auto_inlines_and_a_setting_is_kept(make_world):
    assert LaunchSettings().colliders_out_of_line == AUTO
    assert resolve(AUTO) is False and resolve(True) is True and resolve(False) is False
    for scene in (bed([TOOL]), bed([FLOOR, TOOL], planes=False)):  # a tool over a bed, collider walls
        assert make_world(scene).solver.colliders_out_of_line() is False
    fixed = make_world(bed([TOOL]), launch=LaunchSettings(colliders_out_of_line=True))
    assert fixed.solver.colliders_out_of_line() is True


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
        called = "make_step_kernel__locals__collider_contacts"
        assert called in code
        assert ("WP_NOINLINE void " + called in code) is out_of_line


def test_a_loaded_world_runs_the_kernel_of_the_world_that_saved_it(make_world, tmp_path):
    # saved out of line: loaded with AUTO it keeps that kernel (and its bits); a setting of the
    # loader's own wins, and the same grains built as a new scene inline
    w = make_world(bed([FLOOR], planes=False, n_side=8, layers=2, lift=0.2 * R, vz=-0.5),
                   launch=LaunchSettings(colliders_out_of_line=True))
    w.step(200)  # the bottom layer has landed: pressed into the floor
    saved = w.save_state(tmp_path / "w.npz")
    loaded = World.from_state(saved, device=w.device)
    assert loaded.solver.colliders_out_of_line() is True
    for a in (w, loaded):
        a.step(20)
    np.testing.assert_array_equal(loaded.positions(), w.positions())
    told = World.from_state(saved, device=w.device, launch=LaunchSettings(colliders_out_of_line=False))
    assert told.solver.colliders_out_of_line() is False
    built = make_world(loaded.scene)
    assert built.solver.colliders_out_of_line() is False
