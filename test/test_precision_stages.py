"""float32 and float64 agree; each pass runs when the scene needs it and is absent otherwise."""
import itertools
from pathlib import Path

import numpy as np
import pytest
import warp as wp



def small_pile(precision):
    return {"world": {"device": "cpu", "precision": precision, "dt": 2e-4},
            "material": {"restitution": 0.4, "friction": 0.3, "stiffness": 2e3},
            "particles": [{"block": {"lower": [-0.05, -0.05, 0.01], "upper": [0.05, 0.05, 0.1],
                                     "radius": 0.01, "spacing": 0.022, "jitter": 0.3}}],
            "planes": [{"normal": [0, 0, 1]}]}


def test_float32_and_float64_agree(make_world):
    a = make_world(small_pile("float32"))
    b = make_world(small_pile("float64"))
    for w in (a, b):
        w.step(400)  # 0.08 s: falls ~3 cm and starts to pile
    xa, xb = a.state()["position"], b.state()["position"]
    assert xa.dtype == np.float32 and xb.dtype == np.float64
    # Contacts amplify round-off (chaos), but over 80 ms the piles agree to well under a radius.
    assert np.abs(xa - xb).max() < 1e-4
    assert a.stats()["kinetic_energy"] == pytest.approx(b.stats()["kinetic_energy"], rel=1e-3)


# A line of each pass's Python source, as Warp's code generator copies it into the kernel's C++.
PASS_SOURCE = {"planes": "pl = planes[p]",
               "sphere_colliders": "sums, kin_c = collider_contacts(me, col, law, hist, num_planes, sums)",
               "particles": "listed = nbr.count[i]", "friction": "vt = c.vcp - n * wp.dot(c.vcp, n)"}


def generated_source(world) -> str:
    """The C++ Warp generated for this world's step kernel (on the CPU, from the kernel cache)."""
    module = world.solver.step_kernel(world.variant(), world.stepper.a).module
    # the cache folder is wp_<module name>_<content hash>; the name is unique per variant
    found = sorted([*Path(wp.config.kernel_cache_dir).glob(f"wp_{module.name}_*/*.cpp"),
                    *Path(wp.config.kernel_cache_dir).glob(f"wp_{module.name}_*/*.cu")],
                   key=lambda f: f.stat().st_mtime)
    assert found, f"no generated source for {module.name}"
    return found[-1].read_text()


@pytest.mark.parametrize("planes,ball,pairs,friction,solver",
                         list(itertools.product([0, 1], [0, 1], [0, 1], [0, 1], ["dem"]))
                         + [(1, 1, 1, 1, "impulse"), (0, 0, 0, 0, "impulse")])
def test_each_pass_runs_when_the_scene_needs_it_and_is_not_even_compiled_otherwise(
        make_world, planes, ball, pairs, friction, solver):
    # Every pass has work to do: A lands on the floor while sliding (plane + friction: it must
    # bounce and spin up), B sits inside the ball (pushed out), C and D meet off-centre (they
    # bounce apart and friction spins them). Without gravity, an absent pass changes nothing.
    r = 0.05
    scene = {"world": {"device": "cpu", "solver": solver, "gravity": [0, 0, 0], "dt": 1e-4,
                       "precision": "float64"},
             "material": {"friction": 0.5 if friction else 0.0, "restitution": 0.5},
             "particles": [{"position": [0, 0, r - 0.002], "velocity": [1, 0, -1], "radius": r},  # A
                           {"position": [3, 0, 3.15], "radius": r},  # B, 5 cm inside the ball
                           {"position": [-3, 0, 3], "velocity": [1, 0, 0], "radius": r},  # C
                           {"position": [-3 + 1.9 * r, 0.5 * r, 3], "velocity": [-1, 0, 0], "radius": r}],  # D
             "collisions": {"particles": bool(pairs)}}
    if planes:
        scene["planes"] = [{"normal": [0, 0, 1]}]
    if ball:
        scene["control_sphere"] = {"position": [3, 0, 3], "radius": 0.2}
    world = make_world(scene)
    friction = friction and (planes or ball or pairs)  # friction needs a contact pass to act in
    on = [n for n, flag in (("planes", planes), ("sphere_colliders", ball), ("particles", pairs),
                            ("friction", friction)) if flag]
    expected = (["neighbour_list"] if pairs else []) + [f"{solver}_step[{'+'.join(on) or 'free'}]"]
    assert world.stages == expected
    world.step(150)
    s = world.state()
    v, w = s["velocity"], s["angular_velocity"]

    source = generated_source(world)
    for name, line in PASS_SOURCE.items():
        assert (line in source) == (name in on), f"{name}: generated source disagrees with the stage list"

    assert (v[0, 2] > 0) == bool(planes)  # A bounced off the floor, or passed through it
    assert (abs(w[0, 1]) > 1.0) == bool(planes and friction)  # sliding contact spins A up
    assert (np.linalg.norm(v[1]) > 0.1) == bool(ball)  # B pushed out of the ball
    assert (v[2, 0] < 0) == bool(pairs)  # C bounced back off D
    assert (np.linalg.norm(w[2]) > 1.0) == bool(pairs and friction)  # off-centre contact spins C
    if not friction:
        np.testing.assert_array_equal(w, 0.0)  # no torque code at all: spin untouched, exactly
    assert np.isfinite(s["position"]).all()
