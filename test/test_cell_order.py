"""The state kept in cell order never shows: every answer of the World is in particle order,
however the slots were permuted (at the first step, and again as the particles flow)."""
from dataclasses import replace

import numpy as np
import pytest

from impetus_ros.physics import World, load_scene
from impetus_ros.physics.world import RunawayStateError

R = 0.01


def scattered(make_world, n=300, seed=3, gravity=(0.0, 0.0, -9.81), dt=1e-3) -> World:
    """Particles far apart (no contacts: each flies its own parabola) listed in random order."""
    rng = np.random.default_rng(seed)
    cells = rng.permutation(np.indices((10, 10, 10)).reshape(3, -1).T)[:n]
    x = cells * 0.5 + rng.uniform(-0.05, 0.05, (n, 3))
    v = rng.uniform(-1.0, 1.0, (n, 3))
    base = load_scene({"world": {"device": "cpu", "dt": dt, "gravity": list(gravity)},
                       "material": {"friction": 0.0}, "particles": []})
    return make_world(base.with_particles(x, R, velocity=v))


def test_particles_keep_their_identity_in_cell_order(make_world):
    w = scattered(make_world)
    x0, v0 = w.positions().astype(np.float64).copy(), w.velocities().astype(np.float64).copy()
    w.step(20)
    order = w.storage_order
    assert not np.array_equal(order, np.arange(w.count))  # the slots were permuted
    assert np.array_equal(np.sort(order), np.arange(w.count))
    t = w.time
    g = np.array([0.0, 0.0, -9.81])
    expected = x0 + v0 * t + 0.5 * g * t * t
    np.testing.assert_allclose(w.positions(), expected, atol=2e-4)  # symplectic Euler: O(g t dt)
    np.testing.assert_allclose(w.state()["velocity"], v0 + g * t, atol=1e-5)
    arrays = w.device_arrays()
    np.testing.assert_array_equal(arrays["position"].numpy(), w.positions())
    np.testing.assert_array_equal(arrays["velocity"].numpy(), w.velocities())
    np.testing.assert_array_equal(arrays["radius"].numpy(), w.state()["radius"].astype(np.float32))
    w.step(3)  # a new state: gathered again
    np.testing.assert_array_equal(w.device_arrays()["position"].numpy(), w.positions())
    w.reset()
    np.testing.assert_array_equal(w.positions(), x0.astype(np.float32))


def test_a_particles_four_constants_sit_in_one_row_that_moves_with_it(make_world):
    """radius, 1/m, 1/I and the tangential 1/m_t are columns of one row per slot (a contact reads
    all four of its neighbour's), and the cell order carries the row with the particle."""
    rng = np.random.default_rng(5)
    n = 200
    cells = rng.permutation(np.indices((10, 10, 10)).reshape(3, -1).T)[:n]
    x = cells * 0.5 + rng.uniform(-0.05, 0.05, (n, 3))
    r = rng.uniform(0.5 * R, 1.5 * R, n)
    base = load_scene({"world": {"device": "cpu", "dt": 1e-3}, "material": {"friction": 0.0}, "particles": []})
    w = make_world(base.with_particles(x, r, velocity=rng.uniform(-1.0, 1.0, (n, 3))))
    w.step(20)
    slots = w.storage_order
    assert not np.array_equal(slots, np.arange(n))
    c = w.model.constants
    item = c.packed.numpy().dtype.itemsize
    assert c.packed.shape == (n, 4)
    for k, name in enumerate(c.NAMES):
        col = getattr(c, name)
        assert col.strides == (4 * item,) and col.ptr == c.packed.ptr + k * item, name
    rows = c.packed.numpy()[:n]
    m, rad = w.state()["mass"][slots], w.state()["radius"][slots]
    np.testing.assert_allclose(rows[:, 0], rad, rtol=1e-6)
    np.testing.assert_allclose(rows[:, 1], 1.0 / m, rtol=1e-6)
    np.testing.assert_allclose(rows[:, 2], 1.0 / (0.4 * m * rad * rad), rtol=1e-6)
    np.testing.assert_allclose(rows[:, 3], 3.5 / m, rtol=1e-6)
    np.testing.assert_array_equal(c.radius.numpy()[:n], rows[:, 0])
    w.reset()
    np.testing.assert_allclose(c.packed.numpy()[:n, 0], r, rtol=1e-6)


def test_the_order_follows_the_flow(make_world):
    # grains poured onto a floor: as they move, their slots are sorted again
    w = make_world({"world": {"device": "cpu", "dt": 2e-4},
                    "material": {"restitution": 0.3, "friction": 0.3, "stiffness": 3e3},
                    "particles": [{"block": {"lower": [-0.05, -0.05, 0.05], "upper": [0.05, 0.05, 0.2],
                                             "radius": R, "spacing": 0.025, "jitter": 0.3}}],
                    "planes": [{"normal": [0, 0, 1]}]})
    w.step(1)
    orders = [w.storage_order]
    for _ in range(6):
        w.step(100)
        orders.append(w.storage_order)
    changed = sum(not np.array_equal(a, b) for a, b in zip(orders, orders[1:]))
    assert changed >= 2


def test_a_fault_names_the_particle_not_its_slot(make_world):
    scene = scattered(make_world, n=200, gravity=(0.0, 0.0, 0.0), dt=0.1).scene
    v = scene.velocity.copy()
    v[77] = [0.0, 0.0, 2.0e5]  # past the runaway speed from the start
    w = make_world(replace(scene, velocity=v))
    with pytest.raises(RunawayStateError, match=r"at step 0 \(particle 77,"):
        w.step(1)  # the first step call sorts the slots, then steps
    assert not np.array_equal(w.storage_order, np.arange(w.count))


def test_a_reorder_keeps_the_current_buffer(make_world):
    """The cell order is written back into the buffer the steps read, so the step graphs
    recorded for it keep serving (on CUDA a swapped buffer would run plainly and record anew);
    the steps after it are the ones a world not sorted again takes."""
    w, twin = scattered(make_world), scattered(make_world)
    w.step(1)  # the first step sorts
    twin.step(1)
    current, twins, ids = w.stepper.a, twin.stepper.a, w.solver.cell_order.ids.numpy().copy()
    w.stepper.reorder_due = True
    w.step(5)
    twin.step(5)
    assert not np.array_equal(w.solver.cell_order.ids.numpy(), ids)  # sorted again: they moved
    assert (w.stepper.a is current) == (twin.stepper.a is twins)  # the buffer the steps left current
    np.testing.assert_array_equal(w.positions(), twin.positions())
    np.testing.assert_array_equal(w.velocities(), twin.velocities())
