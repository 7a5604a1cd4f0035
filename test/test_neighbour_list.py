"""The neighbour list with a skin finds exactly the brute-force contact set on moving, colliding
scenes (between its rebuilds too), rebuilds only when something moved, and steps the same
physics as the seed's slots grid (an independent search) where that grid drops nothing."""
import numpy as np
import pytest

from test_grids import brute_force_pairs

R = 0.01


def falling_scene(precision="float32", big=True, jitter=0.4) -> dict:
    """Grains falling onto a floor and a big sphere (more candidates than a list holds), a
    control ball pushed through them."""
    parts = [{"block": {"lower": [-0.06, -0.06, 0.011], "upper": [0.06, 0.06, 0.08],
                        "radius": R, "spacing": 0.0205, "jitter": jitter}}]
    if big:
        parts.append({"position": [0.0, 0.0, 0.13], "radius": 0.045, "mass": 0.5})
    return {"world": {"device": "cpu", "dt": 2e-4, "precision": precision},
            "material": {"restitution": 0.3, "friction": 0.4, "stiffness": 3e3},
            "particles": parts, "planes": [{"normal": [0, 0, 1]}],
            "control_sphere": {"position": [-0.12, 0.0, 0.03], "radius": 0.03}}


def test_the_list_finds_the_brute_force_contacts_while_everything_moves(make_world):
    w = make_world(falling_scene())
    assert "neighbour_list" in w.stages
    rebuilds = []
    for k in range(14):
        w.set_control_sphere([-0.12 + 0.02 * k, 0.0, 0.03], [1.0, 0.0, 0.0])
        w.step(1 + k % 4)
        x = w.positions().astype(np.float64)
        expected = brute_force_pairs(x, w.radius)
        assert len(expected) > 20
        assert w.contact_pairs() == expected, f"call {k}"
        rebuilds.append(w.stats()["neighbour_rebuilds"])
    assert rebuilds[-1] > 1  # it did rebuild while things moved


def test_a_particle_with_more_candidates_than_the_list_holds_walks_the_grid(make_world):
    # 1 cm grains poured around an 8 cm sphere on the floor: it has ~90 candidates, more than
    # a list holds
    big_r = 0.08
    g = np.stack(np.meshgrid(*[np.arange(-0.12, 0.1201, 0.0205)] * 2, np.arange(0.011, 0.2, 0.0205),
                             indexing="ij"), -1).reshape(-1, 3)
    g = g[np.linalg.norm(g - [0.0, 0.0, big_r], axis=1) > big_r + 1.05 * R]
    parts = [{"position": p.tolist(), "radius": R} for p in g]
    parts.append({"position": [0.0, 0.0, big_r], "radius": big_r, "mass": 0.5})
    scene = falling_scene()
    scene.pop("control_sphere")
    w = make_world({**scene, "particles": parts})
    w.step(400)  # the grains have fallen onto and around it
    x = w.positions().astype(np.float64)
    big = len(x) - 1
    expected = brute_force_pairs(x, w.radius)
    assert sum(1 for i, j in expected if big in (i, j)) > 8
    assert w.contact_pairs() == expected


def test_a_resting_pile_seldom_rebuilds(make_world):
    # (one grain rolling away on the floor would make it rebuild every few steps: the test is
    # global, over every particle)
    w = make_world(falling_scene(big=False, jitter=0.0))
    w.step(1000)  # settled
    assert np.linalg.norm(w.velocities(), axis=1).max() < 0.05
    before = w.stats()["neighbour_rebuilds"]
    w.step(200)
    assert w.stats()["neighbour_rebuilds"] - before <= 2


def test_teleporting_rebuilds_the_list(make_world):
    scene = {"world": {"device": "cpu", "gravity": [0, 0, 0]},
             "particles": [{"position": [0, 0, 0], "radius": R}, {"position": [0.5, 0, 0], "radius": R}],
             "bodies": [{"spheres": {"centers": [[0, 0, 0]], "radii": [R]}, "position": [1.0, 0, 0],
                         "mass": 0.01}]}
    w = make_world(scene)
    w.step(2)
    assert w.contact_pairs() == set()
    w.set_body_pose(0, [0.015, 0.0, 0.0])  # onto particle 0
    assert w.contact_pairs() == {(0, 2)}


def test_the_list_steps_the_same_physics_as_the_slots_grid(make_world):
    # float64: summing the same contacts in another order differs by round-off, which the
    # pile's chaos amplifies only slowly over 300 steps. The slots grid's cells hold every grain
    # here (it would count a drop).
    a = make_world(falling_scene("float64"))
    slots = falling_scene("float64")
    slots["world"].update(grid="slots", slots_grid={"dims": 16, "slots_per_cell": 256, "cell_size": 0.1})
    b = make_world(slots)
    assert "neighbour_list" in a.stages and b.stages[0] == "grid_build[slots]"
    for w in (a, b):
        w.step(300)
    assert b.stats()["dropped_particles"] == 0
    np.testing.assert_allclose(a.positions(), b.positions(), atol=1e-9)
    assert a.stats()["contacts"] == b.stats()["contacts"]
    assert a.stats()["kinetic_energy"] == pytest.approx(b.stats()["kinetic_energy"], rel=1e-6)


def test_a_float64_world_far_from_the_origin_loses_no_contact(make_world):
    # 9 km out a float32 copy of the positions rounds by ~1 mm, more than the query's margin:
    # the grid holds the world's own float64 points
    rng = np.random.default_rng(6)
    pos = 9000.0 + rng.uniform(-0.12, 0.12, (1500, 3))
    vel = rng.normal(0.0, 0.3, (1500, 3))
    w = make_world({"world": {"device": "cpu", "dt": 2e-4, "precision": "float64", "gravity": [0, 0, 0]},
                          "material": {"restitution": 0.9, "friction": 0.0, "stiffness": 3e3},
                          "particles": [{"position": p.tolist(), "radius": R, "velocity": v.tolist()}
                                        for p, v in zip(pos, vel)]})
    for _ in range(14):
        w.step(3)
        assert w.contact_pairs() == brute_force_pairs(w.positions(), w.radius)


def test_a_body_flying_into_resting_grains_rebuilds_the_list_itself(make_world):
    # Nothing but the body moves: its spheres alone must raise the flag (the body pass places
    # them after the step kernel), or the grains ahead of it would never enter its list.
    from test_rigid_bodies import brute_force_pairs as body_pairs
    g = np.stack(np.meshgrid(np.arange(0.0, 0.1, 0.025), np.arange(-0.04, 0.041, 0.025),
                             np.arange(-0.04, 0.041, 0.025), indexing="ij"), -1).reshape(-1, 3)
    scene = {"world": {"device": "cpu", "dt": 2e-4, "gravity": [0, 0, 0]},
             "material": {"restitution": 0.3, "friction": 0.4, "stiffness": 3e3},
             "particles": [{"position": p.tolist(), "radius": R} for p in g],
             "bodies": [{"box": {"size": [0.04, 0.04, 0.04], "sphere_radius": 0.01},
                         "position": [-0.06, 0.0, 0.0], "velocity": [2.0, 0.0, 0.0]}]}
    w = make_world(scene)
    touched, before = 0, w.stats()["neighbour_rebuilds"]
    for _ in range(12):
        w.step(10)
        s, b = w.state(), w.body_spheres()
        x = np.concatenate([s["position"], b["position"]]).astype(np.float64)
        r = np.concatenate([s["radius"], b["radius"]])
        expected, _ = body_pairs(x, r, np.concatenate([np.full(w.count, -1), b["body"]]))
        touched = max(touched, sum(1 for i, j in expected if j >= w.count))
        assert w.contact_pairs() == expected
    assert touched > 0  # it did reach the grains
    assert w.stats()["neighbour_rebuilds"] - before > 3  # and its travel rebuilt the list


def test_the_list_holds_16_among_equal_spheres_and_more_as_the_radii_spread():
    import math

    from impetus_ros.physics.neighbours.verlet import CAPACITY_MAX, capacity_for

    assert capacity_for(R, R) == 16  # 12 touch at most; 11-12 candidates in a random pile's skin
    assert capacity_for(R, 1.3 * R) == 24 and capacity_for(R, 2.0 * R) == CAPACITY_MAX
    for r_min, r_max in ((0.0, R), (R, math.inf), (math.nan, R), (R, 50.0 * R)):
        assert capacity_for(r_min, r_max) == CAPACITY_MAX
