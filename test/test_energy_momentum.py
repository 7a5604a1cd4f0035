"""Passive scenes never gain energy; pair forces conserve momentum in a many-body cloud."""
import numpy as np
import pytest


def pile(solver, neighbours="verlet_list", n_side=8, gravity=(0, 0, -9.81), planes=True, spin=False):
    scene = {
        "world": {"dt": 2e-4, "solver": solver, "neighbours": neighbours, "gravity": list(gravity),
                  "device": "cpu", "precision": "float64", "seed": 3},
        "material": {"restitution": 0.5, "friction": 0.4, "stiffness": 2e3},
        # spacing > 2r: no initial overlap, so KE+PE at t=0 is all the energy there is
        "particles": [{"block": {"lower": [-0.1, -0.1, 0.02], "upper": [0.1, 0.1, 0.3],
                                 "radius": 0.01, "spacing": 0.025, "jitter": 0.3,
                                 "velocity": [0.3, -0.2, -0.5]}}],
        "planes": ([{"normal": [0, 0, 1]}, {"normal": [1, 0, 0], "offset": 0.12},
                    {"normal": [-1, 0, 0], "offset": 0.12}] if planes else []),
    }
    return scene


@pytest.mark.parametrize("solver,neighbours", [("dem", "verlet_list"), ("dem", "slots"),
                                               ("impulse", "verlet_list")])
def test_energy_never_grows(make_world, solver, neighbours):
    world = make_world(pile(solver, neighbours))
    e0 = world.stats()
    total0 = e0["kinetic_energy"] + e0["potential_energy"]
    worst = -np.inf
    for _ in range(30):
        world.step(20)
        st = world.stats()
        worst = max(worst, st["kinetic_energy"] + st["potential_energy"] - total0)
    # KE + PE <= E0 (the spring energy is >= 0 and every contact dissipates). Allowance: the
    # symplectic-Euler energy error, tiny at ~30 steps per contact; 0.1% of the initial KE.
    assert worst <= 1e-3 * e0["kinetic_energy"], worst
    st = world.stats()
    lost = total0 - (st["kinetic_energy"] + st["potential_energy"])
    assert lost > 0.05 * e0["kinetic_energy"]  # and contacts do dissipate


@pytest.mark.parametrize("solver", ["dem", "impulse"])
def test_momentum_conserved_in_free_cloud(make_world, solver):
    scene = pile(solver, gravity=(0, 0, 0), planes=False)
    scene["particles"][0]["block"]["spacing"] = 0.0205  # dense: many simultaneous contacts
    scene["particles"].append({"position": [-0.3, 0, 0.15], "velocity": [4, 0, 0], "radius": 0.03,
                               "mass": 0.5})  # a heavy projectile into the block
    world = make_world(scene)
    m = world.state()["mass"][:, None]
    p0 = (m * world.state()["velocity"]).sum(axis=0)
    contacts = 0
    for _ in range(6):  # the cloud flies apart: count the contacts along the way
        world.step(100)
        contacts = max(contacts, world.stats()["contacts"])
    s = world.state()
    assert contacts > 0
    p = (m * s["velocity"]).sum(axis=0)
    np.testing.assert_allclose(p, p0, atol=1e-9 * np.abs(p0).max())
