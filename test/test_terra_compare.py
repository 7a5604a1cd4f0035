"""bench/peers/terra_compare: the curve differences against curves whose difference is known, and
bad files refused in one line with nothing written."""
import json

import numpy as np
import pytest

from impetus_ros.bench.peers import terra_compare as tc
from impetus_ros.bench.terramechanics import FIT_FROM


def results(card="NVIDIA H200", gain=1.0, wheel_gain=1.0, z_top=0.015, z_from=-0.005, grains=3132,
            slips=(0.1, 0.3, 0.5), deme=False):
    """A terramechanics JSON: p = gain * 1e6 z^0.5 from z_from to z_top, sampled unevenly, and
    wheel figures scaled by wheel_gain; a DEME run's file names DEME in its code."""
    deep = [np.geomspace(max(FIT_FROM * 1.01, z_from), z_top, 91)] if z_top > FIT_FROM else []
    z = np.unique(np.concatenate([np.linspace(z_from, min(FIT_FROM, z_top), 7)] * (z_from < FIT_FROM) + deep))
    p = gain * 1e6 * np.sqrt(np.clip(z, 0, None))
    plates = [{"name": n, "b": b, "l": 0.09, "sinkage": z.tolist(), "pressure": (p * b / 0.04).tolist(), "rtf": 0.5}
              for n, b in (("plate_narrow", 0.04), ("plate_wide", 0.08))]
    wheels = [{"slip": s, "speed": 0.1, "spin": 0.1 / ((1 - s) * 0.05), "load": 4.0,
               "drawbar_pull": wheel_gain * (-1.0 + s), "torque": wheel_gain * 0.05 * (1 + s),
               "sinkage": wheel_gain * 0.012, "sinkage_static": 0.012, "vertical_force": 4.0,
               "sim_time": 0.95, "wall_time": 2.5} for s in slips]
    out = {"card": card, "device": "cuda", "scale": 1.0, "grains": grains, "dt": 5e-5,
           "bekker": {"n": 0.5, "k_c": -100.0, "k_phi": 1e6, "r2": 0.99}, "plates": plates, "wheels": wheels}
    if deme:
        out["code"] = "DEME 3.0.19"
    return out


def curve(data, k=0):
    return data["plates"][k]["sinkage"], data["plates"][k]["pressure"]


def test_a_curve_ten_percent_higher_reads_ten_percent_both_ways():
    diff, bias, span, scatter = tc.curve_difference(*curve(results(gain=1.1)), *curve(results()))
    assert diff == pytest.approx(0.10, rel=1e-6) and bias == pytest.approx(0.10, rel=1e-6)
    assert span == pytest.approx((FIT_FROM, 0.015)) and scatter is None


def test_the_grid_spans_only_the_sinkage_every_curve_reached():
    *_, span, _ = tc.curve_difference(*curve(results(z_top=0.010)), *curve(results(z_top=0.015)))
    assert span[1] == pytest.approx(0.010)
    late = results(z_from=0.010, gain=1.1)  # starts deeper: no flat extrapolation down to FIT_FROM
    diff, _, span, _ = tc.curve_difference(*curve(late), *curve(results()))
    assert span == pytest.approx((0.010, 0.015)) and diff == pytest.approx(0.10, rel=1e-3)
    assert tc.curve_difference([0.0, 0.001], [1.0, 2.0], [0.0, 0.001], [1.0, 2.0]) is None  # never past FIT_FROM


def test_scatter_is_on_deme_s_scale_like_the_difference():
    _, _, _, scatter = tc.curve_difference(*curve(results(gain=1.1)), *curve(results(gain=2.0)),
                                           *curve(results(gain=1.3)))
    assert scatter == pytest.approx(0.2 / 2.0, rel=1e-6)
    ours, deme, other = results(wheel_gain=0.8), results(deme=True), results(wheel_gain=0.9, card="cpu")
    _, rows = tc.wheel_rows(ours, deme, other)
    assert {r["key"]: r["scatter"] for r in rows} == pytest.approx({"drawbar_pull": 0.1, "torque": 0.1, "sinkage": 0.1})


def test_wheel_difference_is_signed_over_the_slips():
    slips, rows = tc.wheel_rows(results(wheel_gain=0.8), results(deme=True), None)
    assert slips == [0.1, 0.3, 0.5]
    by = {r["key"]: r for r in rows}
    for key in ("drawbar_pull", "torque", "sinkage"):
        assert by[key]["diff"] == pytest.approx(0.2)
        assert by[key]["bias"] == pytest.approx(0.2 if key == "drawbar_pull" else -0.2)  # pull is negative
        assert by[key]["scatter"] is None


def test_verdict_reads_the_goal_then_the_scatter():
    assert tc.verdict(0.08, None) == "within 10%"
    assert tc.verdict(0.15, 0.2) == "outside 10%, inside the scatter"
    assert tc.verdict(0.3, 0.2) == "outside 10%"
    assert tc.verdict(0.3, None) == "outside 10%"


def write(folder, **files):
    for name, data in files.items():
        (folder / f"{name}.json").write_text(data if isinstance(data, str) else json.dumps(data))


def run(folder, *extra):
    return tc.main([str(folder / "ours.json"), str(folder / "deme.json"), *extra, "--out", str(folder)])


def test_cli_writes_the_table_and_the_plot(tmp_path):
    write(tmp_path, ours=results(gain=1.05), deme=results(deme=True), cpu=results(card="cpu", gain=1.2))
    assert run(tmp_path, "--scatter", str(tmp_path / "cpu.json")) == 0
    text = (tmp_path / "terramechanics_vs_deme_NVIDIA_H200.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| plate pressure, plate_narrow"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:6] == ["5%", "5%", "15%", "within 10%"]  # the scatter run against ours: 0.15 on DEME's 1
    assert (tmp_path / "terramechanics_vs_deme_NVIDIA_H200.png").stat().st_size > 1000
    assert not list(tmp_path.glob("*.partial"))


def _bad(kind):
    """(ours, deme, scatter or None, what the one line says) for each way a file can be wrong."""
    ok, dm = results(), results(deme=True)
    plate = lambda d, **kv: {**d, "plates": [{**d["plates"][0], **kv}, d["plates"][1]]}  # noqa: E731
    wheel = lambda d, **kv: {**d, "wheels": [{**d["wheels"][0], **kv}, *d["wheels"][1:]]}  # noqa: E731
    return {
        "a JSON string": ('"card grains dt plates wheels"', dm, None, "not a JSON object"),
        "a number": ("5", dm, None, "not a JSON object"),
        "plates a mapping": ({**ok, "plates": {}}, dm, None, "plates: must be a list of objects"),
        "a plate without sinkage": (plate(ok, sinkage=None), dm, None, "plates[0]: sinkage and pressure must be lists"),
        "empty curves": (plate(ok, sinkage=[], pressure=[]), dm, None, "plates[0]: sinkage and pressure must be lists"),
        "pressure shorter": (plate(ok, pressure=ok["plates"][0]["pressure"][:-1]), dm, None, "of one length"),
        "sinkage as text": (plate(ok, sinkage=[str(v) for v in ok["plates"][0]["sinkage"]]), dm, None,
                            "finite numbers"),
        "NaN pressure": (plate(ok, pressure=[float("nan")] * 98), dm, None, "finite numbers"),
        "load then unload": (plate(ok, sinkage=ok["plates"][0]["sinkage"][:49] + ok["plates"][0]["sinkage"][:49][::-1]),
                             dm, None, "plates[0].sinkage: must rise"),
        "a wheel without sim_time": (wheel(ok, sim_time=None), dm, None, "wheels[0].sim_time"),
        "wall time 0": (wheel(ok, wall_time=0), dm, None, "wheels[0].wall_time: must be more than 0"),
        "slip null": (wheel(ok, slip=None), dm, None, "wheels[0].slip"),
        "a card as a list": ({**ok, "card": ["x"]}, dm, None, "card: must be the card's name"),
        "DEME as ours": (dm, dm, None, "a DEME run's file is the second argument"),
        "ours as DEME": (ok, ok, None, "not a DEME run's file"),
        "renamed plates": (ok, {**dm, "plates": [{**p, "name": p["name"] + "_x"} for p in dm["plates"]]}, None,
                           "not the same runs"),
        "other slips": (ok, results(deme=True, slips=(0.2, 0.4, 0.6)), None, "not the same runs"),
        "nothing to compare": ({**ok, "plates": [], "wheels": []}, {**dm, "plates": [], "wheels": []}, None,
                               "no plates and no wheels"),
        "never past 2 mm": (results(z_top=0.0015), results(z_top=0.0015, deme=True), None, "share no sinkage"),
        "DEME pressure 0": (ok, {**dm, "plates": [{**p, "pressure": [0.0] * len(p["pressure"])} for p in dm["plates"]]},
                            None, "share no sinkage"),
        "DEME sinkage 0": (ok, {**dm, "wheels": [{**w, "sinkage": 0.0} for w in dm["wheels"]]}, None,
                           "0 at every slip"),
        "scatter from DEME": (ok, dm, results(card="cpu", deme=True), "a DEME run's file is the second argument"),
        "scatter from the same card": (ok, dm, results(), "the scatter is ours on another device"),
        "another card": (ok, results(card="NVIDIA H100 80GB HBM3", deme=True), None, "compare runs of one card"),
        "another bed": (ok, results(grains=219300, deme=True), None, "not the same bed"),
    }[kind]


@pytest.mark.parametrize("kind", ["a JSON string", "a number", "plates a mapping", "a plate without sinkage",
                                  "empty curves", "pressure shorter", "sinkage as text", "NaN pressure",
                                  "load then unload", "a wheel without sim_time", "wall time 0", "slip null",
                                  "a card as a list", "DEME as ours", "ours as DEME", "renamed plates", "other slips",
                                  "nothing to compare", "never past 2 mm", "DEME pressure 0", "DEME sinkage 0",
                                  "scatter from DEME", "scatter from the same card", "another card", "another bed"])
def test_a_bad_file_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, kind):
    ours, deme, scatter, says = _bad(kind)
    write(tmp_path, ours=ours, deme=deme, **({"other": scatter} if scatter else {}))
    extra = ["--scatter", str(tmp_path / "other.json")] if scatter else []
    assert run(tmp_path, *extra) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and "Traceback" not in err
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".json"] * (3 if scatter else 2)


def test_an_output_that_cannot_be_written_loses_nothing(tmp_path, capsys):
    write(tmp_path, ours=results(), deme=results(deme=True))
    (tmp_path / "terramechanics_vs_deme_NVIDIA_H200.png").mkdir()  # in the way of the plot
    assert run(tmp_path) == 2
    assert "cannot write" in capsys.readouterr().err
    assert not (tmp_path / "terramechanics_vs_deme_NVIDIA_H200.md").exists() and not list(tmp_path.glob("*.partial"))


def test_a_card_name_never_leaves_the_output_folder(tmp_path):
    write(tmp_path, ours=results(card="../../evil card"), deme=results(card="../../evil card", deme=True))
    assert run(tmp_path) == 0
    written = [p.name for p in tmp_path.glob("terramechanics_vs_deme_*.md")]
    assert len(written) == 1 and "evil_card" in written[0]
    assert not list(tmp_path.parent.parent.glob("evil*"))
