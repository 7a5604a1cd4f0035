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
