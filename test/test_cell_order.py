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


def z_order_keys(cells: np.ndarray, masks) -> np.ndarray:
    """Reference: each cell's wrapped indices' bits interleaved, x then y then z at each bit, an
    axis dropping out once its mask has no bits left."""
    keys = np.zeros(len(cells), dtype=np.int64)
    pos = 0
    for k in range(31):
        for a in range(3):
            if masks[a] >> k:
                keys |= (((cells[:, a] & masks[a]) >> k) & 1) << pos
                pos += 1
    return keys


def test_slots_run_along_the_z_order_curve_of_the_cells(make_world):
    # a block of threads then holds a compact lump of cells, not a thin slab of one row
    w = scattered(make_world, gravity=(0.0, 0.0, 0.0))
    x0 = w.positions().astype(np.float64).copy()
    w.step(1)  # the first step call sorts the slots (where the particles start), then steps
    grid = w.stepper.solver.neighbours.grid
    masks = [int(m) for m in grid.dims.numpy()[0]]
    cells = np.floor(x0 * float(grid.inv_cell)).astype(np.int64)
    keys = z_order_keys(cells, masks)[w.storage_order]
    assert np.all(np.diff(keys) >= 0)
    ties = np.diff(keys) == 0  # a stable sort: particles of one cell keep their listed order
    assert np.all(np.diff(w.storage_order)[ties] > 0)
    assert len(np.unique(keys)) > 100  # many cells, so the order is a real test


def test_the_z_order_curve_fills_a_cube_in_nested_bricks():
    import warp as wp
    from impetus_ros.physics.neighbours.buckets import make_bucket_funcs
    curve_of = make_bucket_funcs("float32")[3]

    @wp.kernel
    def keys_of(c: wp.array(dtype=wp.vec3i), mask: wp.vec3i, out: wp.array(dtype=wp.int32)):
        i = wp.tid()
        out[i] = curve_of(c[i], mask)

    n = 16
    cells = np.indices((n, n, n)).reshape(3, -1).T.astype(np.int32)
    cells = np.concatenate([cells, cells - n])  # negative indices wrap onto the same cells
    out = wp.zeros(len(cells), dtype=wp.int32, device="cpu")
    wp.launch(keys_of, dim=len(cells), inputs=[wp.array(cells, dtype=wp.vec3i, device="cpu"),
                                                 wp.vec3i(n - 1, n - 1, n - 1), out], device="cpu")
    keys = out.numpy()
    assert np.array_equal(keys[: n ** 3], keys[n ** 3:])
    assert np.array_equal(np.sort(keys[: n ** 3]), np.arange(n ** 3))  # one place per cell
    by_key = cells[: n ** 3][np.argsort(keys[: n ** 3])]
    for side in (2, 4, 8):  # every run of side^3 places is one side^3 brick of cells
        for run in by_key.reshape(-1, side ** 3, 3):
            assert np.all(run.max(axis=0) - run.min(axis=0) == side - 1)
