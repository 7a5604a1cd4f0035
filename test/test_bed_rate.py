"""bench/peers/bed_rate.py: our side on a tiny bed (its sanity figures make physical sense), the
--compare join of an ours file and a DEME-shaped file, and the DEME side's step arithmetic. The
DEME side itself needs a CUDA GPU and is not run here."""
import json
import math

import numpy as np
import pytest

from impetus_ros.bench.peers import bed_rate as br

N = 1000  # 10 x 10 x 10 grains: the 10 R stirrer spans the box's width, a plough
STEPS = 1280  # timed; with the warm-up the stirrer moves 1536 steps, 3 cm along x, 8 mm down
SETTLE = 0.01  # s


@pytest.fixture(scope="module")
def rows(device):
    return {case: br.run_ours(br.bed(N, case, steps=STEPS, settle=SETTLE), device) for case in br.CASES}


def weight_times_radius(b: br.Bed) -> float:
    return b.grain_mass * 9.81 * b.radius


def test_resting_bed_stays_on_the_floor_and_nearly_still(rows):
    r = rows["resting"]
    b = br.bed(N, "resting")
    assert r["n"] == b.count == 1000
    assert r["steps_done"] == STEPS  # the timed steps, and only they, after settle and warm-up
    assert abs(r["lowest_centre_over_r"] - 1.0) < 0.1  # not sunk into the floor, not lifted off it
    # grains slower on average than sqrt(0.2 g R) ~ 0.1 m/s (an exploding lattice moves at ~1 m/s)
    assert r["kinetic_energy_per_grain"] < 0.1 * weight_times_radius(b)
    assert 1.0 < r["contacts_per_grain"] < 12.0
    assert r["stirrer_x_final"] is None and r["sphere_steps_per_s"] > 0


def test_stirrer_moves_as_told_and_pushes_grains(rows):
    rest, stir = rows["resting"], rows["stirred"]
    travel = br.STIRRER_VELOCITY[0] * (br.WARM_STEPS + STEPS) * br.DT
    assert stir["stirrer_x_final"] - stir["stirrer_x_start"] == pytest.approx(travel, rel=1e-9)
    assert stir["kinetic_energy_per_grain"] > 3.0 * rest["kinetic_energy_per_grain"]
    assert stir["grains_moved_over_r"] >= 5 > rest["grains_moved_over_r"]
    assert stir["lowest_centre_over_r"] > 0.5  # nothing pushed through the floor
    # grains pushed on by more than R have moved past half the list's skin: it was rebuilt
    assert stir["list_rebuilds"] >= 1 and isinstance(rest["list_rebuilds"], int)
    # it started just above this bed: its bottom no higher than the gap over the highest grain under
    # it, and no lower than a grain below that one (the bed's roughness)
    bottom = stir["stirrer_z_start"] / br.RADIUS - br.STIRRER_RADII
    assert stir["top_over_r"] - 1.0 < bottom <= stir["top_over_r"] + br.STIRRER_GAP + 1e-9


def test_bed_box_holds_the_lattice_and_parks_the_stirrer_above_it():
    b = br.bed(N, "stirred")
    (x0, x1), (y0, y1), (z0, z1) = b.box
    p, r = b.positions, b.radius
    assert z0 == 0.0 and p[:, 2].min() >= r  # the bottom layer touches the floor
    assert p[:, 0].min() - r > x0 and p[:, 0].max() + r < x1 and p[:, 1].min() - r > y0 and p[:, 1].max() + r < y1
    park_bottom = b.stirrer.park[2] - b.stirrer.radius
    assert park_bottom - (p[:, 2].max() + r) == pytest.approx(br.PARK_CLEARANCE * r)
    assert b.stirrer.park[2] + b.stirrer.radius < z1  # inside DEME's domain
    # the start clears every grain by the gap, and one grain by exactly that
    start = np.asarray(b.stirrer_start(p))
    gaps = np.linalg.norm(p - start, axis=1) - b.stirrer.radius - r
    assert gaps.min() == pytest.approx(br.STIRRER_GAP * r, rel=1e-9)


@pytest.mark.parametrize("dt", [2e-5, 1e-5, 5e-5])
def test_deme_durations_give_whole_chunks(dt):
    """DEME 3.0.19 steps `for (t = 0; t < duration; t += h)` with h = float(dt): chunk x dt makes one
    step more (checked against its host code, kernels stubbed), (chunk - 1/2) h exactly chunk."""
    h = float(np.float32(dt))

    def deme_steps(duration):
        t, k = 0.0, 0
        while t < duration:
            t += h
            k += 1
        return k

    assert deme_steps(br.CHUNK * dt) == br.CHUNK + 1  # why bed_rate does not ask for chunk x dt
    assert deme_steps(br.deme_duration(br.CHUNK, dt)) == br.CHUNK
    assert deme_steps(br.deme_duration(1000, dt)) == 1000


# ---- --compare ----------------------------------------------------------------------------------

def row(n, case, sps, **over):
    r = {"n": n, "case": case, "dt": 2e-5, "steps": 2048, "settle_steps": 1000, "warm_steps": 256,
         "steps_done": 2048, "substeps_min": 1, "substeps_max": 1, "setup_s": 1.5, "wall_s": n * 2048 / sps,
         "sphere_steps_per_s": sps, "rtf": 2048 * 2e-5 * sps / (n * 2048), "contacts_per_grain": 4.5,
         "potential_pairs_per_grain": None, "lowest_centre_over_r": 0.99, "kinetic_energy_per_grain": 1e-8,
         "grains_moved_over_r": 0, "top_over_r": 40.5, "stirrer_x_start": None, "stirrer_z_start": None,
         "stirrer_x_final": None, "stirrer_x_expected": None, "bytes_per_grain": 700.0, "list_rebuilds": None}
    r.update(over)
    assert set(r) == set(br.ROW_FIELDS)  # the hand-made rows are shaped as the engines write them
    return r


def write(folder, engine, card, rows):
    doc = {"engine": engine, "card": card, "device": "cuda:0", "date": "2026-01-01 00:00:00",
           "code": "DEME 3.0.19" if engine == "deme" else "impetus_ros test", "command": "by hand", "rows": rows}
    (folder / f"bed_rate_{engine}_{br.card_tag(card)}.json").write_text(json.dumps(doc))


CARD = "NVIDIA H100 80GB HBM3"


def table_rows(md: str) -> dict:
    """{(N, case): cells} of the comparison's table."""
    out = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("|") and cells[0].isdigit():
            out[(int(cells[0]), cells[1])] = cells
    return out


def test_compare_joins_ours_and_deme_row_by_row(tmp_path):
    stirred = dict(stirrer_x_start=0.05, stirrer_z_start=0.2, stirrer_x_final=0.096, stirrer_x_expected=0.096)
    write(tmp_path, "ours", CARD, [row(9680, "resting", 2.0e8), row(9680, "stirred", 1.0e8, **stirred),
                                   row(97336, "resting", 3.0e8)])
    write(tmp_path, "deme", CARD, [row(9680, "resting", 5.0e7, potential_pairs_per_grain=6.25),
                                   row(9680, "stirred", 4.0e7, **stirred, kinetic_energy_per_grain=2e-6)])
    assert br.main(["--compare", str(tmp_path)]) == 0
    md = (tmp_path / f"bed_rate_{br.card_tag(CARD)}.md").read_text()
    t = table_rows(md)
    assert set(t) == {(9680, "resting"), (9680, "stirred"), (97336, "resting")}
    head = [c.strip() for c in next(ln for ln in md.splitlines() if ln.startswith("| N |")).strip("|").split("|")]
    col = {name: i for i, name in enumerate(head)}
    assert t[(9680, "resting")][col["ours / DEME"]] == "4.00"
    assert t[(9680, "stirred")][col["ours / DEME"]] == "2.50"
    assert t[(9680, "resting")][col["DEME potential pairs/grain"]] == "6.25"
    assert t[(9680, "stirred")][col["KE/grain J"]] == "1e-08 / 2e-06"  # ours / DEME, side by side
    assert t[(9680, "stirred")][col["stirrer x m (v t)"]] == "0.0960 / 0.0960 (0.0960)"
    assert t[(97336, "resting")][col["DEME sphere-steps/s"]] == "—"  # no DEME row: no ratio
    assert t[(97336, "resting")][col["ours / DEME"]] == "—"
    assert "What differs" in md and "DEME 3.0.19" in md


def test_compare_refuses_two_cards(tmp_path, capsys):
    write(tmp_path, "ours", CARD, [row(9680, "resting", 2.0e8)])
    write(tmp_path, "deme", "NVIDIA H200", [row(9680, "resting", 5.0e7)])
    assert br.main(["--compare", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "different cards" in err and CARD in err and "NVIDIA H200" in err
    assert not list(tmp_path.glob("*.md"))


def test_missing_deme_is_one_line_and_exit_2(tmp_path, capsys):
    try:
        import deme  # noqa: F401
        pytest.skip("deme is installed here")
    except ImportError:
        pass
    assert br.main(["--engine", "deme", "--sizes", "1000", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot import deme" in err
    assert not list(tmp_path.iterdir())


def test_rows_refuse_unknown_or_missing_fields():
    with pytest.raises(KeyError, match="missing"):
        br.make_row(n=1)
    fields = dict.fromkeys(br.ROW_FIELDS, 0) | {"extra": 1}
    with pytest.raises(KeyError, match="extra"):
        br.make_row(**fields)
    assert math.isclose(br.sphere_mass(2600.0, 0.005), 2600.0 * 4 / 3 * math.pi * 0.005 ** 3)


def test_settle_stops_at_rest_and_the_timed_run_starts_from_that_bed(tmp_path, capsys):
    """--engine settle steps until the bed's kinetic energy is below REST_KE a grain, saves it,
    and a timed run from --beds starts there with the grains still."""
    n = 64  # 4 layers
    assert br.main(["--engine", "settle", "--sizes", str(n), "--device", "cpu", "--out", str(tmp_path)]) == 0
    line = capsys.readouterr().out
    assert f"settled N={n}: at rest after" in line
    with np.load(br.bed_file(tmp_path, n)) as saved:
        assert saved["kinetic_energy_per_grain"] < br.REST_KE
        assert 0.0 < float(saved["settle_s"]) < br.SETTLE_MAX
        start = saved["positions"]
    r = br.run_ours(br.bed(n, "resting", steps=128, settle=0.0, start=br.load_start(tmp_path, n)), "cpu")
    assert r["settle_steps"] == 0 and r["grains_moved_over_r"] == 0
    assert r["kinetic_energy_per_grain"] < 10 * br.REST_KE and r["lowest_centre_over_r"] < 1.0
    assert start.shape == (n, 3)


def test_settle_that_ends_before_rest_refuses_and_saves_nothing(tmp_path, capsys):
    assert br.main(["--engine", "settle", "--sizes", "64", "--settle", "0.01", "--device", "cpu",
                    "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "N=64: not at rest after 0.01 s (kinetic energy" in err and "--settle S" in err
    assert not br.bed_file(tmp_path, 64).exists()
    with pytest.raises(SystemExit):
        br.main(["--engine", "settle", "--sizes", "64", "--settle", "0", "--out", str(tmp_path)])


def test_ours_launch_settings_come_from_the_flags_and_go_with_ours_only(tmp_path):
    out = ["--out", str(tmp_path)]
    assert br.launch_settings(br.parse(["--engine", "ours", *out])) is None  # the World's own
    got = br.launch_settings(br.parse(["--engine", "ours", "--max-registers", "72", "--block-dim", "64", *out]))
    assert (got.max_registers, got.block_dim) == (72, 64)
    assert br.launch_settings(br.parse(["--engine", "ours", "--max-registers", "0", *out])).max_registers is None
    for bad in (["--engine", "deme", "--max-registers", "64"], ["--engine", "settle", "--block-dim", "64"],
                ["--engine", "ours", "--max-registers", "300"], ["--engine", "ours", "--block-dim", "100"]):
        with pytest.raises(SystemExit):
            br.parse([*bad, *out])
    assert br.main(["--engine", "ours", "--sizes", "64", "--cases", "resting", "--steps", "64", "--settle", "0",
                    "--device", "cpu", "--max-registers", "72", *out]) == 0
    (saved,) = tmp_path.glob("bed_rate_ours_*.json")
    doc = json.loads(saved.read_text())
    assert doc["launch"] == {"max_registers": 72, "block_dim": None} and doc["rows"][0]["steps_done"] == 64
    assert doc["code"].endswith(", --max-registers 72)")  # what --compare's table names ours by


def test_a_refused_settle_leaves_no_older_bed_and_the_other_sizes_go_on(tmp_path, capsys, monkeypatch):
    n = 64
    assert br.main(["--engine", "settle", "--sizes", str(n), "--device", "cpu", "--out", str(tmp_path)]) == 0
    assert br.main(["--engine", "settle", "--sizes", str(n), "--settle", "0.01", "--device", "cpu",
                    "--out", str(tmp_path)]) == 2
    assert not br.bed_file(tmp_path, n).exists()  # the older bed is not left to start from
    done = []

    def settle(size, *args):
        if size == 27:
            raise br.NotAtRest(f"N={size}: not at rest")
        done.append(size)
        return f"settled N={size}"

    monkeypatch.setattr(br, "settle_ours", settle)
    assert br.main(["--engine", "settle", "--sizes", "8", "27", "64", "--device", "cpu", "--out", str(tmp_path)]) == 2
    assert done == [8, 64] and "N=27: not at rest" in capsys.readouterr().err


def test_beds_missing_or_still_moving_are_refused_before_any_work(tmp_path, capsys):
    args = ["--engine", "ours", "--sizes", "64", "--device", "cpu", "--beds", str(tmp_path), "--out", str(tmp_path)]
    assert br.main(args) == 2
    assert "no settled bed of 64 grains" in capsys.readouterr().err
    np.savez(br.bed_file(tmp_path, 64), positions=br.bed(64, "resting").positions, kinetic_energy_per_grain=1e-5)
    assert br.main(args) == 2
    assert "saved still moving (kinetic energy 1e-05 J a grain" in capsys.readouterr().err
    assert not list(tmp_path.glob("bed_rate_ours_*.json"))
    for bad in (["--settle", "1e-6"], ["--settle", "1e308", "--dt", "1e-5"]):  # under a step, or no end
        with pytest.raises(SystemExit):
            br.parse(["--engine", "settle", *bad, "--out", str(tmp_path)])


def test_a_launch_sweep_keeps_a_file_a_setting_and_compare_takes_one_at_a_time(tmp_path, capsys):
    run = ["--engine", "ours", "--sizes", "8", "--cases", "resting", "--steps", "64", "--settle", "0",
           "--device", "cpu", "--out", str(tmp_path)]
    assert br.main([*run, "--max-registers", "64"]) == 0 and br.main([*run, "--max-registers", "96"]) == 0
    assert br.main(run) == 0
    assert sorted(p.name for p in tmp_path.glob("bed_rate_ours_*.json")) == [
        "bed_rate_ours_CPU.json", "bed_rate_ours_CPU_regs64.json", "bed_rate_ours_CPU_regs96.json"]
    assert br.main(["--compare", str(tmp_path)]) == 2
    assert "more than one launch setting" in capsys.readouterr().err
