"""Neighbour grids against the brute-force O(N^2) contact set."""
import numpy as np
import pytest



def brute_force_pairs(x, r):
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    touching = d < r[:, None] + r[None, :]
    i, j = np.nonzero(np.triu(touching, k=1))
    return set(zip(i.tolist(), j.tolist()))


def cloud_scene(neighbours, rng, clusters, precision="float64", dims=64):
    parts = []
    for centre, half, count in clusters:
        pos = centre + rng.uniform(-half, half, (count, 3))
        rad = rng.uniform(0.01, 0.03, count)  # mixed radii: the cell size follows the largest
        parts += [{"position": p.tolist(), "radius": float(r), "mass": 0.01}
                  for p, r in zip(pos, rad)]
    world = {"device": "cpu", "precision": precision, "neighbours": neighbours, "gravity": [0, 0, 0]}
    if neighbours == "slots":
        world["slots_grid"] = {"dims": dims, "slots_per_cell": 64}  # big enough: nothing dropped
    return {"world": world, "particles": parts}


CLUSTERS = {
    "negative_coords": [(np.array([-3.7, -0.2, -5.1]), 0.3, 1500)],
    "far_apart": [(np.array([-120.0, 40.0, -8.0]), 0.2, 700),
                  (np.array([95.0, -60.0, 300.0]), 0.2, 700),
                  (np.array([0.0, 0.0, 0.0]), 0.1, 300)],
}


@pytest.mark.parametrize("layout", sorted(CLUSTERS))
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_the_verlet_list_finds_the_exact_contact_set(layout, precision, make_world):
    rng = np.random.default_rng(7)
    world = make_world(cloud_scene("verlet_list", rng, CLUSTERS[layout], precision))
    s = world.state()
    x = s["position"].astype(np.float64)
    expected = brute_force_pairs(x, s["radius"].astype(np.float32 if precision == "float32" else np.float64))
    found = world.contact_pairs()
    assert len(expected) > 200
    if precision == "float64":
        assert found == expected
    else:  # float32 distances may flip pairs that touch to within float32 round-off only
        d = {p: np.linalg.norm(x[p[0]] - x[p[1]]) - s["radius"][p[0]] - s["radius"][p[1]]
             for p in found ^ expected}
        assert all(abs(v) < 1e-6 for v in d.values()), d


def test_slots_grid_matches_brute_force_when_nothing_dropped(make_world):
    rng = np.random.default_rng(11)
    world = make_world(cloud_scene("slots", rng, CLUSTERS["negative_coords"]))
    s = world.state()
    assert world.contact_pairs() == brute_force_pairs(s["position"], s["radius"])
    world.step(1)
    assert world.stats()["dropped_particles"] == 0


def test_slots_grid_counts_drops_from_a_full_cell(make_world):
    # 7 particles inside one 0.1 m cell (slots_per_cell 4): at least 3 are dropped.
    rng = np.random.default_rng(2)
    pos = 0.05 + rng.uniform(-0.02, 0.02, (7, 3))
    scene = {"world": {"device": "cpu", "neighbours": "slots", "gravity": [0, 0, 0],
                       "slots_grid": {"dims": 8, "slots_per_cell": 4, "lower": [0, 0, 0],
                                      "cell_size": 0.1}},
             "particles": [{"position": p.tolist(), "radius": 0.01, "mass": 0.01} for p in pos]}
    world = make_world(scene)
    world.step(1)
    assert world.stats()["dropped_particles"] == 3
    # ... and contacts of the dropped ones are lost, which the Verlet list never does
    slots_pairs = world.contact_pairs()
    scene["world"]["neighbours"] = "verlet_list"
    sorted_pairs = make_world(scene).contact_pairs()
    assert slots_pairs < sorted_pairs


def test_slots_grid_counts_particles_outside_its_domain(make_world):
    scene = {"world": {"device": "cpu", "neighbours": "slots", "gravity": [0, 0, 0],
                       "slots_grid": {"dims": 4, "lower": [0, 0, 0], "cell_size": 0.1}},
             "particles": [{"position": [0.05, 0.05, 0.05], "radius": 0.01},
                           {"position": [5.0, 0.05, 0.05], "radius": 0.01}]}
    world = make_world(scene)
    world.step(1)
    assert world.stats()["dropped_particles"] == 1
