"""The stability benchmark's matrix, pinned at small N (on the test device): every case ends
finite or stopped by a fault, and what the engine did, as the numbers the bench reports."""
import pytest

from impetus_ros.bench.stability import run_matrix
from impetus_ros.physics import NonFiniteStateError, SceneError

IMPACTS = ("impact 100 m/s on the floor plane", "impact 1000 m/s on the floor plane",
           "impact 100 m/s particle on particle", "impact 1000 m/s particle on particle")
BODIES = ("rigid body 1e3x a grain's mass on the pile", "rigid body at 100 m/s onto the pile and floor")


@pytest.fixture(scope="module")
def rows(device):
    return {r.case: r for r in run_matrix(scale=1, device=device)}


def test_every_case_is_finite_or_stopped_with_a_fault(rows):
    assert len(rows) == 20
    for r in rows.values():
        assert r.finite or isinstance(r.fault, NonFiniteStateError), r


def test_nothing_tunnels(rows):
    # every case that checks for it (and only those) measured a clearance, and it is positive
    assert {name for name, r in rows.items() if r.clearance is not None} == {*IMPACTS, *BODIES}
    for name in (*IMPACTS, *BODIES):
        assert rows[name].clearance > 0, rows[name]
    for name in IMPACTS:
        assert rows[name].max_penetration < 0.6  # the hard core holds (0.5 r) within a step
    # 1000 m/s at dt 2e-4 is 10 radii per step: the world substeps to half a radius per substep
    assert rows["impact 1000 m/s on the floor plane"].substeps[1] >= 20


def test_rigid_bodies_neither_tunnel_nor_lose_their_restitution(rows):
    heavy, impact = (rows[name] for name in BODIES)
    for r in (heavy, impact):
        assert r.finite and r.fault is None and r.clearance > 0, r
        assert r.energy_growth <= 1e-3 * r.e0, r
    # a flat impact: each touching sphere is damped for its share of the body's load
    assert impact.rebound == pytest.approx(0.3, rel=0.15), impact


def test_step_size_limits(rows):
    refused = rows["dt at 1.5x the stable limit"]
    assert isinstance(refused.fault, SceneError) and str(refused.fault).startswith("world.dt:"), refused
    auto = rows["dt at 1.5x the stable limit, substeps auto"]
    assert auto.fault is None and auto.substeps[0] >= 2, auto  # 1.5x needs two substeps from the start
    stiff = rows["stiff contacts (stiffness x1e3 at dt 2e-4)"]
    assert stiff.fault is None and stiff.substeps[0] > 1, stiff


def test_passive_cases_do_not_gain_energy(rows):
    # These start without overlaps: any energy gain would be the integrator's, not stored springs.
    for name in ("stiff contacts (stiffness x1e3 at dt 2e-4)", "dt at 0.9x the stable limit",
                 "dt at 1.5x the stable limit, substeps auto", "mass ratio 1:1e5 (heavy sphere on the pile)",
                 "impact 1000 m/s on the floor plane"):
        r = rows[name]
        assert r.energy_growth <= 1e-3 * r.e0, r


def test_overlaps_are_released_no_faster_than_the_cap(rows):
    # Deep initial overlaps hold far more spring energy than the cap allows out: the release
    # must keep every particle near the cap and add no more than the cap's kinetic energy.
    for name in ("coincident centres (10 at one point)", "deep initial overlaps (spacing 0.5 r)",
                 "dense packing (100 centres in one 2r cell), sorted"):
        r = rows[name]
        assert 0.5 * 10.0 < r.max_speed <= 1.2 * 10.0, r
        assert r.energy_growth <= r.release_bound, r


def test_real_impacts_keep_their_restitution_above_the_cap(rows):
    # 100 and 1000 m/s are 10x and 100x the release cap: a cap on every contact shows here.
    for name in ("impact 100 m/s on the floor plane", "impact 1000 m/s on the floor plane",
                 "impact 100 m/s particle on particle", "impact 1000 m/s particle on particle"):
        r = rows[name]
        assert r.rebound == pytest.approx(r.restitution, rel=0.15), r


def test_slots_grid_reports_drops_in_dense_packing(rows):
    assert rows["dense packing (100 centres in one 2r cell), slots"].dropped > 0
    assert rows["dense packing (100 centres in one 2r cell), sorted"].dropped == 0


def test_heavy_bodies_are_warned_about_and_held_by_the_hard_core(rows):
    r = rows["mass ratio 1:1e5 (heavy sphere on the pile)"]
    assert r.mass_ratio == pytest.approx(1e5)
    # the engine's two warnings for it: the ratio itself, and the weight the hard core must carry
    assert any(m.startswith("mass ratio") for m in r.warnings), r.warnings
    assert any(m.startswith("heaviest particle") for m in r.warnings), r.warnings
    assert r.max_penetration < 0.6
