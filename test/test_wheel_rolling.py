"""bench/peers/wheel_rolling: the variants are the scenes they say, and the table reads the rows."""
import json
import math

import pytest

from impetus_ros.bench import terramechanics as tm
from impetus_ros.bench.peers import wheel_rolling as wr


def scene(name):
    return tm._loaded(wr.variant_scene(name), tm.CONFIG)


def test_as_shipped_is_the_wheel_scene_from_the_bed_s_grains():
    s, shipped = scene("as_shipped"), tm._loaded(tm.read_scene(tm.WHEEL_SCENE), tm.CONFIG)
    assert s.initial_state is None and shipped.initial_state is not None
    assert s.material(0) == shipped.material(0)
    assert [c.material for c in s.colliders] == [-1] * len(s.colliders)  # rigid, the grain's material


def test_deme_lever_doubles_grain_on_grain_rolling_only():
    s = scene("deme_lever")
    mu_r = scene("as_shipped").material(0).rolling_friction
    assert s.material(0).rolling_friction == pytest.approx(2 * mu_r)
    (tool,) = s.materials
    assert tool.rolling_friction == pytest.approx(mu_r)
    assert tool.youngs_modulus == s.material(0).youngs_modulus
    assert {c.material for c in s.colliders} == {1}
    (rule,) = s.material_pairs
    assert (rule.a, rule.b) == (0, 1) and rule.rolling_friction == pytest.approx(mu_r)
    assert math.isnan(rule.friction) and math.isnan(rule.restitution)


def test_walls_only_also_frees_the_wheel():
    s = scene("walls_only")
    tools = scene("tools_only")
    assert s.material(0) == tools.material(0) and [(r.a, r.b, r.rolling_friction) for r in s.material_pairs] == \
        [(0, 0, 0.0)]
    rolling = {c.name: c.rolling_friction for c in s.colliders}
    assert rolling.pop(tm.WHEEL) == 0.0 and all(math.isnan(v) for v in rolling.values())  # the walls: the grain's
    assert [c.material for c in s.colliders] == [-1] * len(s.colliders)  # all rigid


def test_tools_only_drops_rolling_resistance_between_grains_alone():
    s = scene("tools_only")
    shipped = scene("as_shipped")
    assert s.material(0) == shipped.material(0) and not s.materials  # the walls and the wheel: rigid, mu_r 0.05
    assert [c.material for c in s.colliders] == [-1] * len(s.colliders)
    (rule,) = s.material_pairs
    assert (rule.a, rule.b) == (0, 0) and rule.rolling_friction == 0.0
    assert math.isnan(rule.friction) and math.isnan(rule.restitution)


def test_none_has_no_rolling_resistance():
    assert scene("none").material(0).rolling_friction == 0.0
    with pytest.raises(ValueError, match="one of as_shipped"):
        wr.variant_scene("epsd")


def test_the_table_sets_each_variant_beside_deme_slip_by_slip():
    rows = [{"variant": v, "slip": s, "drawbar_pull": -1.0 + s + k, "torque": 0.05, "sinkage": 0.01 + 0.001 * k,
             "sinkage_static": 0.011 + 0.001 * k, "rtf": 0.01} for k, v in enumerate(wr.VARIANTS) for s in (0.1, 0.5)]
    deme = {"card": "NVIDIA H200", "code": "DEME 3.0.19",
            "wheels": [{"slip": 0.1, "drawbar_pull": -1.5, "torque": 0.03, "sinkage": 0.013, "sinkage_static": 0.0125}]}
    free = dict(deme, grain_rolling=0.0, wheels=[dict(deme["wheels"][0], drawbar_pull=-1.2),
                                                  {"slip": 0.5, "drawbar_pull": -0.6, "torque": 0.05,
                                                   "sinkage": 0.016, "sinkage_static": 0.017}])
    text = wr.report(rows, [deme, free], "CPU", "cmd", "abc1234")
    assert ("| slip | as_shipped | deme_lever | tools_only | walls_only | none | DEME (NVIDIA H200) "
            "| DEME, Crr 0 between grains (NVIDIA H200) |") in text
    assert ("| 0.1 | -0.9 / 0.05 / 10.00 | 0.1 / 0.05 / 11.00 | 1.1 / 0.05 / 12.00 | 2.1 / 0.05 / 13.00 "
            "| 3.1 / 0.05 / 14.00 | -1.5 / 0.03 / 13.00 | -1.2 / 0.03 / 13.00 |") in text
    assert ("| 0.5 | -0.5 / 0.05 / 10.00 | 0.5 / 0.05 / 11.00 | 1.5 / 0.05 / 12.00 | 2.5 / 0.05 / 13.00 "
            "| 3.5 / 0.05 / 14.00 | — | -0.6 / 0.05 / 16.00 |") in text
    assert ("as_shipped 11.00 mm, deme_lever 12.00 mm, tools_only 13.00 mm, walls_only 14.00 mm, none 15.00 mm, "
            "DEME (NVIDIA H200) 12.50 mm, DEME, Crr 0 between grains (NVIDIA H200) 12.50 mm") in text
    assert "impetus_ros abc1234 on CPU" in text
    # terra_compare's measure, over the slips each DEME column shares with ours
    assert "| as_shipped | 40% / 67% / 23% (1 slip) | 22% / 25% / 31% |" in text


def test_rows_saved_by_two_runs_make_one_table(tmp_path):
    row = {"slip": 0.1, "drawbar_pull": -1.0, "torque": 0.03, "sinkage": 0.01, "sinkage_static": 0.011, "rtf": 0.01}
    for name, v in (("a.json", "as_shipped"), ("b.json", "none")):
        (tmp_path / name).write_text(json.dumps({"card": "cpu", "device": "cpu", "commit": "abc1234",
                                                 "rows": [dict(row, variant=v)]}))
    assert wr.main(["--rows", str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--from-rows", "--slips", "0.1",
                    "--out", str(tmp_path)]) == 0
    text = (tmp_path / "wheel_rolling_cpu.md").read_text()
    assert "| 0.1 | -1 / 0.03 / 10.00 | -1 / 0.03 / 10.00 |" in text and "| slip | as_shipped | none |" in text
    (tmp_path / "b.json").write_text(json.dumps({"card": "cpu", "device": "cpu", "commit": "other",
                                                 "rows": [dict(row, variant="none")]}))
    with pytest.raises(SystemExit):
        wr.main(["--rows", str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--from-rows", "--out", str(tmp_path)])


def test_a_file_that_is_not_deme_s_is_refused(tmp_path, capsys):
    (tmp_path / "ours.json").write_text('{"card": "cpu", "wheels": []}')
    with pytest.raises(SystemExit) as exc:
        wr.main(["--deme", str(tmp_path / "ours.json"), "--out", str(tmp_path)])
    assert exc.value.code == 2 and "not a DEME terramechanics results file" in capsys.readouterr().err


def test_deme_runs_with_the_materials_crr_replaced_say_so():
    from impetus_ros.bench import terramechanics as tm
    from impetus_ros.bench.peers import deme_terramechanics as peer
    raw = peer.with_rolling(tm.read_scene(tm.WHEEL_SCENE), 0.0)
    assert peer.material_of(raw)["Crr"] == 0.0
    shipped = tm.read_scene(tm.WHEEL_SCENE)
    assert peer.material_of(peer.with_rolling(shipped, None))["Crr"] == float(shipped["material"]["rolling_friction"])
    assert wr.deme_label({"card": "H200", "rolling": 0.0}) == "DEME, Crr 0 (H200)"
    assert wr.deme_label({"card": "H200", "rolling": 0.1, "grain_rolling": 0.0}) == \
        "DEME, Crr 0.1, Crr 0 between grains (H200)"


def test_the_table_s_command_names_every_deme_file_after_one_flag(tmp_path):
    """--deme takes its files after one flag (a second --deme would replace the first's)."""
    rows = [{"variant": "none", "slip": 0.1, "drawbar_pull": -1.0, "torque": 0.05, "sinkage": 0.01,
             "sinkage_static": 0.011, "rtf": 0.01}]
    (tmp_path / "rows.json").write_text(json.dumps({"card": "cpu", "device": "cpu", "commit": "abc1234", "rows": rows}))
    names = []
    for k in range(2):
        d = {"card": f"GPU {k}", "code": "DEME 3.0.19", "rolling": float(k),
             "wheels": [{"slip": 0.1, "drawbar_pull": -1.1, "torque": 0.05, "sinkage": 0.01, "sinkage_static": 0.01}]}
        (tmp_path / f"d{k}.json").write_text(json.dumps(d))
        names.append(str(tmp_path / f"d{k}.json"))
    rows_file = str(tmp_path / "rows.json")
    assert wr.main(["--from-rows", "--rows", rows_file, "--deme", *names, "--out", str(tmp_path)]) == 0
    text = (tmp_path / "wheel_rolling_cpu.md").read_text()
    assert "`python -m impetus_ros.bench.peers.wheel_rolling --deme d0.json d1.json --slips 0.1`" in text
    assert "DEME, Crr 0 (GPU 0)" in text and "DEME, Crr 1 (GPU 1)" in text


def test_a_dt_of_its_own_runs_and_is_named(tmp_path):
    """--dt: every variant's scene steps at it, the table says so and takes a name of its own,
    and rows of two dts do not make one table."""
    assert all(wr.variant_scene(v, 2.5e-5)["world"]["dt"] == 2.5e-5 for v in wr.VARIANTS)
    assert wr.variant_scene("none")["world"]["dt"] == wr.scene_dt()
    row = {"variant": "none", "slip": 0.1, "dt": 2.5e-5, "drawbar_pull": -1.0, "torque": 0.05, "sinkage": 0.01,
           "sinkage_static": 0.011, "rtf": 0.01}
    rows_file = tmp_path / "rows.json"
    rows_file.write_text(json.dumps({"card": "cpu", "device": "cpu", "commit": "abc1234", "rows": [row]}))
    assert wr.main(["--from-rows", "--rows", str(rows_file), "--out", str(tmp_path)]) == 0
    text = (tmp_path / "wheel_rolling_cpu_dt2.5e-05.md").read_text()
    assert f"on CPU, dt 2.5e-05 s (the scene's: {wr.scene_dt():g} s)" in text
    assert "wheel_rolling --dt 2.5e-05 --slips 0.1`" in text
    old = dict(row, slip=0.3)
    del old["dt"]  # a row from before --dt: the scene's
    with pytest.raises(ValueError, match="rows from more than one dt"):
        wr.report([row, old], [], "CPU", "cmd")
    with pytest.raises(SystemExit):
        wr.main(["--dt", "0", "--out", str(tmp_path)])


def test_rows_with_a_dt_that_is_no_number_are_refused(tmp_path):
    row = {"variant": "none", "slip": 0.1, "dt": None, "drawbar_pull": -1.0, "torque": 0.05, "sinkage": 0.01,
           "sinkage_static": 0.011, "rtf": 0.01}
    rows_file = tmp_path / "rows.json"
    rows_file.write_text(json.dumps({"card": "cpu", "device": "cpu", "commit": "abc1234", "rows": [row]}))
    with pytest.raises(SystemExit):
        wr.main(["--from-rows", "--rows", str(rows_file), "--out", str(tmp_path)])
    near = dict(row, dt=wr.scene_dt() * (1 + 1e-12))  # the scene's, as a sum may give it
    rows_file.write_text(json.dumps({"card": "cpu", "device": "cpu", "commit": "abc1234", "rows": [near]}))
    assert wr.main(["--from-rows", "--rows", str(rows_file), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "wheel_rolling_cpu.md").is_file() and not list(tmp_path.glob("*_dt*"))
