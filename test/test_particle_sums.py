"""World.stats()'s particle sums (reduced on the device) against the same sums in numpy over the
state copied to the host, and the contact count against the pair set."""
import numpy as np
import pytest

from test_energy_momentum import pile


def host_sums(world):
    s = world.state()
    v, w, x = (s[k].astype(np.float64) for k in ("velocity", "angular_velocity", "position"))
    m, r = s["mass"], s["radius"]
    ke = 0.5 * np.sum(m * np.sum(v * v, axis=1)) + 0.5 * np.sum(0.4 * m * r ** 2 * np.sum(w * w, axis=1))
    return ke, float(-np.sum(m * (x @ world.gravity))), float(np.linalg.norm(v, axis=1).max())


@pytest.mark.parametrize("precision,rel", [("float32", 1e-6), ("float64", 1e-12)])
def test_energies_and_speed_match_numpy(make_world, precision, rel):
    scene = pile("dem", spin=True)
    scene["world"]["precision"] = precision
    world = make_world(scene)
    world.step(200)  # a moving, colliding pile, its state kept in cell order by now
    assert not np.array_equal(world.storage_order, np.arange(world.count))
    st = world.stats()
    ke, pe, vmax = host_sums(world)
    assert st["kinetic_energy"] == pytest.approx(ke, rel=rel)
    assert st["potential_energy"] == pytest.approx(pe, rel=rel)
    assert st["max_speed"] == pytest.approx(vmax, rel=rel)
    assert 0.0 < st["max_penetration"] < 0.5 * 0.01  # in contact, and less than the hard core


def test_contacts_count_both_sides_of_every_pair(make_world):
    # a slightly squeezed lattice at rest without gravity: the same pairs before and after a step
    scene = pile("dem", gravity=(0, 0, 0), planes=False)
    block = scene["particles"][0]["block"]
    block.update(spacing=0.0199, jitter=0.0, velocity=[0.0, 0.0, 0.0])
    world = make_world(scene)
    world.step(1)
    pairs = world.contact_pairs()
    assert len(pairs) > 100
    assert world.stats()["contacts"] == 2 * len(pairs)


def test_empty_world(make_world):
    scene = pile("dem")
    scene["particles"] = []
    st = make_world(scene).stats()
    assert (st["kinetic_energy"], st["contacts"], st["max_speed"], st["max_penetration"]) == (0, 0, 0, 0)
