"""float32 and float64 agree; the generated pass list matches what each scene needs."""
import itertools

import numpy as np
import pytest

from impetus_ros.physics import World


def small_pile(precision):
    return {"world": {"device": "cpu", "precision": precision, "dt": 2e-4},
            "material": {"restitution": 0.4, "friction": 0.3, "stiffness": 2e3},
            "particles": [{"block": {"lower": [-0.05, -0.05, 0.01], "upper": [0.05, 0.05, 0.1],
                                     "radius": 0.01, "spacing": 0.022, "jitter": 0.3}}],
            "planes": [{"normal": [0, 0, 1]}]}


def test_float32_and_float64_agree():
    a = World.from_scene(small_pile("float32"))
    b = World.from_scene(small_pile("float64"))
    for w in (a, b):
        w.step(400)  # 0.08 s: falls ~3 cm and starts to pile
    xa, xb = a.state()["position"], b.state()["position"]
    assert xa.dtype == np.float32 and xb.dtype == np.float64
    # Contacts amplify round-off (chaos), but over 80 ms the piles agree to well under a radius.
    assert np.abs(xa - xb).max() < 1e-4
    assert a.stats()["kinetic_energy"] == pytest.approx(b.stats()["kinetic_energy"], rel=1e-3)


@pytest.mark.parametrize("planes,ball,pairs,friction,solver",
                         list(itertools.product([0, 1], [0, 1], [0, 1], [0, 1], ["dem"]))
                         + [(1, 1, 1, 1, "impulse"), (0, 0, 0, 0, "impulse")])
def test_stages_match_scene(planes, ball, pairs, friction, solver):
    scene = {"world": {"device": "cpu", "solver": solver},
             "material": {"friction": 0.3 if friction else 0.0},
             "particles": [{"position": [0, 0, 1], "radius": 0.05},
                           {"position": [0.5, 0, 1], "radius": 0.05}],
             "collisions": {"particles": bool(pairs)}}
    if planes:
        scene["planes"] = [{"normal": [0, 0, 1]}]
    if ball:
        scene["control_sphere"] = {"position": [0, 0, 3], "radius": 0.2}
    world = World.from_scene(scene)
    on = [n for n, flag in (("planes", planes), ("control_sphere", ball), ("particles", pairs),
                            ("friction", friction)) if flag]
    expected = ([f"grid_build[sorted]"] if pairs else []) + [f"{solver}_step[{'+'.join(on) or 'free'}]"]
    assert world.stages == expected
    world.step(2)  # every variant compiles and runs
    assert np.isfinite(world.state()["position"]).all()
