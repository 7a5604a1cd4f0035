"""bench/peers/terra_compare: the curve differences against curves whose difference is known."""
import json

import numpy as np
import pytest

from impetus_ros.bench.peers import terra_compare as tc
from impetus_ros.bench.terramechanics import FIT_FROM


def results(card="NVIDIA H200", gain=1.0, wheel_gain=1.0, z_top=0.015, grains=3132, slips=(0.1, 0.3, 0.5)):
    """A terramechanics JSON: p = gain * 1e6 z^0.5 from FIT_FROM / 2 down to z_top, sampled
    unevenly, and wheel figures scaled by wheel_gain."""
    z = np.concatenate([np.linspace(-0.005, FIT_FROM, 7), np.geomspace(FIT_FROM * 1.01, z_top, 91)])
    p = gain * 1e6 * np.sqrt(np.clip(z, 0, None))
    plates = [{"name": n, "b": b, "l": 0.09, "sinkage": z.tolist(), "pressure": (p * b / 0.04).tolist(), "rtf": 0.5}
              for n, b in (("plate_narrow", 0.04), ("plate_wide", 0.08))]
    wheels = [{"slip": s, "speed": 0.1, "spin": 0.1 / ((1 - s) * 0.05), "load": 4.0,
               "drawbar_pull": wheel_gain * (-1.0 + s), "torque": wheel_gain * 0.05 * (1 + s),
               "sinkage": wheel_gain * 0.012, "sinkage_static": 0.012, "vertical_force": 4.0,
               "sim_time": 0.95, "wall_time": 2.5} for s in slips]
    return {"card": card, "device": "cuda", "scale": 1.0, "grains": grains, "dt": 5e-5,
            "bekker": {"n": 0.5, "k_c": -100.0, "k_phi": 1e6, "r2": 0.99}, "plates": plates, "wheels": wheels}


def test_a_curve_ten_percent_higher_reads_ten_percent_both_ways():
    a, b = results(gain=1.1), results()
    diff, bias, span = tc.curve_difference(a["plates"][0]["sinkage"], a["plates"][0]["pressure"],
                                           b["plates"][0]["sinkage"], b["plates"][0]["pressure"])
    assert diff == pytest.approx(0.10, rel=1e-6) and bias == pytest.approx(0.10, rel=1e-6)
    assert span == pytest.approx((FIT_FROM, 0.015))


def test_the_grid_stops_at_the_shallower_run():
    a, b = results(z_top=0.010), results(z_top=0.015)
    *_, span = tc.curve_difference(a["plates"][0]["sinkage"], a["plates"][0]["pressure"],
                                   b["plates"][0]["sinkage"], b["plates"][0]["pressure"])
    assert span[1] == pytest.approx(0.010)
    assert tc.curve_difference([0.0, 0.001], [1.0, 2.0], [0.0, 0.001], [1.0, 2.0]) is None  # never past FIT_FROM


def test_wheel_difference_is_over_the_shared_slips_and_signed():
    ours, deme = results(wheel_gain=0.8, slips=(0.1, 0.3, 0.5, 0.7)), results(slips=(0.1, 0.3, 0.5))
    slips, rows = tc.wheel_rows(ours, deme, None)
    assert slips == [0.1, 0.3, 0.5]
    by = {r["key"]: r for r in rows}
    for key in ("drawbar_pull", "torque", "sinkage"):
        assert by[key]["diff"] == pytest.approx(0.2) and by[key]["bias"] == pytest.approx(-0.2 if key != "drawbar_pull" else 0.2)
        assert by[key]["scatter"] is None


def test_verdict_reads_the_goal_then_the_scatter():
    assert tc.verdict(0.08, None) == "within 10%"
    assert tc.verdict(0.15, 0.2) == "outside 10%, inside the scatter"
    assert tc.verdict(0.3, 0.2) == "outside 10%"
    assert tc.verdict(0.3, None) == "outside 10%"


def test_cli_writes_the_table_and_the_scatter(tmp_path, capsys):
    for name, data in (("ours", results(gain=1.05)), ("deme", results()), ("cpu", results(card="cpu", gain=1.2))):
        (tmp_path / f"{name}.json").write_text(json.dumps(data))
    assert tc.main([str(tmp_path / "ours.json"), str(tmp_path / "deme.json"), "--scatter", str(tmp_path / "cpu.json"),
                    "--out", str(tmp_path)]) == 0
    text = (tmp_path / "terramechanics_vs_deme_NVIDIA_H200.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| plate pressure, plate_narrow"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:6] == ["5%", "5%", "14%", "within 10%"]  # the scatter run against ours: 1.2 / 1.05 - 1


@pytest.mark.parametrize("change, says", [({"card": "NVIDIA H100 80GB HBM3"}, "compare runs of one card"),
                                          ({"grains": 219300}, "not the same bed")])
def test_two_scenes_or_cards_are_refused_in_one_line(tmp_path, capsys, change, says):
    (tmp_path / "ours.json").write_text(json.dumps(results()))
    (tmp_path / "deme.json").write_text(json.dumps({**results(), **change}))
    assert tc.main([str(tmp_path / "ours.json"), str(tmp_path / "deme.json"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1
    assert not list(tmp_path.glob("*.md"))


def test_a_file_that_is_not_a_result_names_itself(tmp_path, capsys):
    (tmp_path / "ours.json").write_text("{\"card\": 1}")
    (tmp_path / "deme.json").write_text(json.dumps(results()))
    assert tc.main([str(tmp_path / "ours.json"), str(tmp_path / "deme.json"), "--out", str(tmp_path)]) == 2
    assert "ours.json: no 'grains'" in capsys.readouterr().err
