"""bench/bed_cost.py: each variant changes exactly what it names in bed_rate's bed (walls, rolling,
friction, the law), the linear variant's spring lasts as long as Hertz's contact at the speed it
names, and a tiny run writes one row per variant with what it stepped."""
import json
import math

import numpy as np
import pytest

from impetus_ros.bench import bed_cost as bc
from impetus_ros.bench.peers import bed_rate as br
from impetus_ros.physics import World


def scene_of(variant: str):
    return bc.variant_scene(br.bed(300, "resting", settle=0.0), variant, "cpu")


def test_each_variant_changes_what_it_names_and_nothing_else():
    bed = scene_of("bed")
    assert len(bed.planes) == 5 and bed.contact_model == "hertz_mindlin"
    assert bed.friction > 0 and bed.rolling_friction > 0
    assert len(scene_of("floor").planes) == 1 and np.allclose(scene_of("floor").planes[0], bed.planes[0])
    assert scene_of("no_rolling").rolling_friction == 0 and scene_of("no_rolling").friction == bed.friction
    nf = scene_of("no_friction")
    assert nf.friction == 0 and nf.rolling_friction == 0 and len(nf.planes) == 5
    lin = scene_of("linear")
    assert lin.contact_model == "linear" and lin.rolling_friction == bed.rolling_friction
    w = World.from_scene(nf)
    assert not w.solver.variant().history  # no friction, no rolling: no contact history at all


def test_the_linear_spring_lasts_as_long_as_hertz_at_its_speed():
    mat = br.bed(300, "resting").material
    k = bc.linear_stiffness(mat, br.RADIUS)
    m_star = 0.5 * br.sphere_mass(mat["density"], br.RADIUS)
    e_star = mat["youngs_modulus"] / (2.0 * (1.0 - mat["poisson_ratio"] ** 2))
    r_star, v = 0.5 * br.RADIUS, bc.HERTZ_SPEED
    # Hertz's duration from energy: 2 delta_max / v * int_0^1 dx / sqrt(1 - x^(5/2)), that
    # integral being Gamma(1 + 2/5) Gamma(1/2) / Gamma(2/5 + 1/2)
    delta_max = (15.0 * m_star * v * v / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    integral = math.gamma(1.4) * math.gamma(0.5) / math.gamma(0.9)
    t_hertz = 2.0 * delta_max / v * integral
    assert math.pi * math.sqrt(m_star / k) == pytest.approx(t_hertz, rel=3e-3)


def test_a_tiny_run_writes_a_row_per_variant(tmp_path, device):
    assert bc.main(["--sizes", "300", "--steps", "64", "--variants", "bed", "no_friction", "--device", device,
                    "--out", str(tmp_path)]) == 0
    data = json.loads(next(tmp_path.glob("bed_cost_*.json")).read_text())
    rows = {r["variant"]: r for r in data["rows"]}
    n = br.bed(300, "resting").count  # the lattice nearest 300
    assert set(rows) == {"bed", "no_friction"}
    for r in rows.values():
        assert r["n"] == n and r["steps"] == 64 and r["sphere_steps_per_s"] > 0
        assert 0 < r["listed_per_grain"] <= r["most_listed"] <= r["capacity"] == 16  # equal spheres
        assert r["over_capacity"] == 0 and r["history_overflow"] == 0
    md = next(tmp_path.glob("bed_cost_*.md")).read_text()
    assert f"| {n} | bed |" in md and f"| {n} | no_friction |" in md


def test_a_missing_bed_is_said_before_any_work(tmp_path):
    with pytest.raises(FileNotFoundError, match="no settled bed of 300 grains"):
        bc.main(["--sizes", "300", "--beds", str(tmp_path), "--out", str(tmp_path)])
