"""bench/peers/rolling_pair.py, our side: the two scenes that tell our rolling law from DEME's run
as that docstring says, with Hertz-Mindlin sand and a floor material of their own (the peer's
side needs DEME on a GPU: results/rolling_pair_<card>.md)."""
import pytest

from impetus_ros.bench.peers import rolling_pair as rp


@pytest.mark.parametrize("case", rp.CASES)
def test_ours_follows_epsd_on_a_wall_and_between_grains(case):
    mat = rp.sand()
    r = rp.run_ours(case, mat, "cpu")
    want = r["predicted"]["ours"]
    assert r["rate"] == pytest.approx(want, rel=0.02)  # mu_r R* m g / I, R* = R on the wall, R / 2 between grains
    assert r["drift"] < 1.0e-7  # the stack stands
    if case == "gear":
        assert r["predicted"]["deme"] == [0.0, 0.0]  # what DEME's law gives the same pair
        assert all(abs(w) < 0.9 * rp.W0 for w in r["spin_end"])


@pytest.mark.parametrize("grain_mu_r, floor_mu_r", [(0.05, 0.0), (0.0, 0.05)])
def test_a_colliders_own_rolling_friction_is_the_one_a_grain_on_it_feels(grain_mu_r, floor_mu_r):
    """The wall case on a rigid floor whose inline material gives its own mu_r: the grain's spin
    slows at that mu_r's rate, whatever the grain's own (a wheel on which grains roll freely)."""
    from impetus_ros.physics import World
    mat = dict(rp.sand(), mu_r=grain_mu_r)
    raw = rp.ours_scene("wall", mat)
    del raw["materials"], raw["material_pairs"]
    raw["colliders"][0]["material"] = {"friction": 0.0, "rolling_friction": floor_mu_r}
    world = World.from_scene(raw, device="cpu")
    t, spins = [0.0], [world.state()["angular_velocity"][:, 1].copy()]
    while t[-1] < rp.WINDOW[1]:
        world.step(rp.RECORD_EVERY)
        t.append(world.time)
        spins.append(world.state()["angular_velocity"][:, 1].copy())
    rate = rp.row("wall", "ours", t, spins, [[0.0, 0.0]], mat)["rate"][0]
    want = rp.predicted("wall", dict(mat, mu_r=floor_mu_r))["ours"][0]
    shipped = rp.predicted("wall", dict(mat, mu_r=0.05))["ours"][0]
    assert rate == pytest.approx(want, abs=0.02 * abs(shipped))
