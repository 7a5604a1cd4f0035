"""The terramechanics scenes against mechanics (bench/terramechanics.py; config/sand_bed.yaml's
saved bed, config/plate_sinkage.yaml, config/wheel_on_sand.yaml): what the colliders carry is the
bed's weight, at rest and while a plate presses; a plate feels nothing until it touches and more
the deeper it goes; a driven wheel needs a driving torque, and more slip gives more drawbar pull,
more torque and more sinkage. The runs are short (the CPU steps this bed at ~90 s a simulated
second): the full presses and slip sweeps, with Bekker's fit, are the benchmark's
(results/terramechanics_cpu.md). Also the peer (DEME) script's meshes and the fits' arithmetic."""
from __future__ import annotations

import numpy as np
import pytest

from impetus_ros.bench import terramechanics as tm
from impetus_ros.bench.peers import deme_terramechanics as peer
from impetus_ros.physics import SceneError, load_scene

BED_COLLIDERS = ("floor", "wall_x_min", "wall_x_max", "wall_y_min", "wall_y_max")


def bed_weight(world) -> float:
    return float(world.state()["mass"].sum()) * abs(world.gravity[2])


def carried(world, names) -> np.ndarray:
    """The force the grains put on ``names`` together, averaged since each one's last read."""
    return sum(world.collider_wrench(n)[0] for n in names)


# ---- the bed -----------------------------------------------------------------------------------

def test_the_floor_and_walls_carry_the_saved_beds_weight(device):
    from impetus_ros.physics import World
    world = World.from_state(tm.BED_FILE, device=device)
    for n in BED_COLLIDERS:
        world.collider_wrench(n)
    world.step(100)
    force = carried(world, BED_COLLIDERS)
    w = bed_weight(world)
    assert force[2] == pytest.approx(-w, rel=0.01)  # the grains push the floor down with their weight
    assert abs(force[0]) < 0.01 * w and abs(force[1]) < 0.01 * w  # the side walls' pushes cancel
    # the side walls hold the bed in: the grains push each one outward
    assert world.collider_wrench("wall_x_min")[0][0] < 0 < world.collider_wrench("wall_x_max")[0][0]


@pytest.mark.parametrize("start", ["built", "reset"])
def test_the_first_read_after_a_start_is_the_beds_weight_not_more(device, start):
    """A world built from the scene (the bed as its initial state), or reset: the dry run that
    counts the initial contacts pushes the colliders too, but no time passes in it, so the first
    read's average is the one step's."""
    from impetus_ros.physics import World
    world = World.from_scene(tm.WHEEL_SCENE, device=device)
    if start == "reset":
        world.step(3)
        world.reset()
    world.step(1)
    assert carried(world, BED_COLLIDERS)[2] == pytest.approx(-bed_weight(world), rel=0.05)


def test_a_dry_run_of_the_step_pushes_no_collider(device):
    """contact_pairs runs the step as a dry run (as the initial contact count does): it takes no
    time, so the floor's and walls' next averaged wrench is the one of a world that did not call it."""
    from impetus_ros.physics import World
    plain, probed = (World.from_scene(tm.WHEEL_SCENE, device=device) for _ in range(2))
    for w in (plain, probed):
        w.step(2)
        carried(w, BED_COLLIDERS)
    assert probed.contact_pairs()  # a bed: pairs in contact
    for w in (plain, probed):
        w.step(1)
    ref = carried(plain, BED_COLLIDERS)
    assert ref[2] == pytest.approx(-bed_weight(plain), rel=0.05)
    np.testing.assert_allclose(carried(probed, BED_COLLIDERS), ref, rtol=1e-6, atol=1e-6)


def test_the_numpy_reader_gives_the_saved_worlds_grains(device):
    from impetus_ros.physics import World
    positions, radii = tm.bed_grains(tm.BED_FILE)
    state = World.from_state(tm.BED_FILE, device=device).state()
    mine = np.lexsort(positions.T)
    theirs = np.lexsort(state["position"].T.astype(np.float64))
    assert np.array_equal(positions[mine], state["position"][theirs].astype(np.float64))
    assert np.allclose(radii[mine], state["radius"][theirs], rtol=1e-6)


def test_a_scaled_bed_has_the_cube_of_the_scale_more_grains():
    one = load_scene(tm.scaled(tm.read_scene(tm.BED_SCENE), 1.0, None), base_dir=tm.CONFIG)
    half = load_scene(tm.scaled(tm.read_scene(tm.BED_SCENE), 0.5, None), base_dir=tm.CONFIG)
    assert half.count / one.count == pytest.approx(8.0, rel=0.1)  # a finer lattice fills its box a bit better
    assert half.dt == pytest.approx(0.5 * one.dt)
    assert sorted(set(np.round(half.radius, 9))) == pytest.approx(sorted(set(np.round(0.5 * one.radius, 9))))


def test_a_lengthened_box_is_the_same_trench_longer():
    raw = tm.read_scene(tm.WHEEL_SCENE)
    one = load_scene(tm.scaled(tm.read_scene(tm.BED_SCENE), 1.0, None), base_dir=tm.CONFIG)
    two = load_scene(tm.scaled(tm.read_scene(tm.BED_SCENE), 1.0, None, length=2), base_dir=tm.CONFIG)
    assert two.count == 2 * one.count  # the lattices' spacing divides the box: one bed again beside it
    (x0, x1), ys, zs = tm.box_inside(raw)
    (lx0, lx1), lys, lzs = tm.box_inside(tm.lengthened(raw, 3))
    assert (lx0, lx1 - lx0, *lys, *lzs) == pytest.approx((x0, 3 * (x1 - x0), *ys, *zs))
    long = tm.lengthened(raw, 3)
    for name in ("floor", "wall_y_min", "wall_y_max"):  # they still reach from wall to wall
        _, item = tm.collider_entry(long, name, "box", mode="static")
        half = float(item["shape"]["box"]["size"][0]) / 2
        assert float(item["position"][0]) - half < lx0 and float(item["position"][0]) + half > lx1
    _, wheel = tm.collider_entry(long, tm.WHEEL, "cylinder")
    assert wheel == tm.collider_entry(raw, tm.WHEEL, "cylinder")[1]  # the tool stays where it was
    assert tm.lengthened(raw, 1) is raw
    for bad in (0, 1.5):
        with pytest.raises(ValueError, match="length"):
            tm.lengthened(raw, bad)


# ---- the plate ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def pressed(device):
    """The narrow plate pressed 8 mm in at 8 cm/s, then 0.01 s more with every collider read."""
    world = tm.make_world(tm.PLATE_SCENE, 1.0, tm.BED_FILE, device)
    run = tm.press_plate(world, "plate_narrow", speed=0.08, depth=0.008, approach_speed=0.3, approach_to=0.002)
    names = BED_COLLIDERS + ("plate_narrow",)
    for n in names:
        world.collider_wrench(n)
    world.step(200)
    parts = {n: world.collider_wrench(n)[0] for n in names}
    return run, parts, bed_weight(world)


def test_a_plate_feels_nothing_before_it_touches(pressed):
    run, *_ = pressed
    z = np.asarray(run.sinkage)
    assert (z < -0.004).sum() >= 3  # it started above every grain
    assert run.force_before_contact == 0.0


def test_the_plates_pressure_rises_with_sinkage(pressed):
    run, *_ = pressed
    z, p = np.asarray(run.sinkage), np.asarray(run.pressure)
    shallow, deep = p[(z >= 0.0) & (z < 0.003)], p[z >= 0.005]
    assert len(shallow) >= 3 and len(deep) >= 3
    assert deep.mean() > 1.15 * shallow.mean() > 0  # measured 1.34 (8 mm at 8 cm/s: a short, fast press)


def test_the_colliders_carry_the_bed_and_nothing_more_while_the_plate_presses(pressed):
    _, parts, w = pressed
    plate = parts["plate_narrow"][2]
    assert plate > 0.3 * w  # the grains push the plate up with a good part of their weight ...
    below = sum(parts[n] for n in BED_COLLIDERS)[2]
    assert below < -(w + 0.9 * plate)  # ... and push the floor and walls down with that much more
    assert below + plate == pytest.approx(-w, rel=0.03)  # all together: the bed's weight


# ---- the wheel ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def slips(device):
    """The wheel at 10% and 70% slip (short runs: 2.5 cm at 0.2 m/s after 0.04 s of sinking in)."""
    world = tm.make_world(tm.WHEEL_SCENE, 1.0, tm.BED_FILE, device)
    out = {}
    for s in (0.1, 0.7):
        world.reset()
        out[s] = tm.drive_wheel(world, s, speed=0.2, travel=0.025, sink_time=0.04, load=4.0)
    return out


def test_a_driven_wheel_needs_a_driving_torque(slips):
    for run in slips.values():
        assert run.torque > 0
    assert slips[0.7].torque > slips[0.1].torque


def test_more_slip_gives_more_drawbar_pull_and_more_sinkage(slips):
    assert slips[0.7].drawbar_pull > slips[0.1].drawbar_pull + 0.2
    assert slips[0.7].sinkage > slips[0.1].sinkage > 0


def test_the_bed_carries_the_wheels_load(slips):
    for run in slips.values():
        # still settling after 0.04 s of sinking in: 3% and 14% over the load, measured
        assert run.vertical_force == pytest.approx(run.load, rel=0.25)
        assert run.spin == pytest.approx(run.speed / ((1 - run.slip) * 0.05))


def test_a_wheel_slip_outside_0_to_1_is_refused(device):
    world = tm.make_world(tm.WHEEL_SCENE, 1.0, tm.BED_FILE, device)
    with pytest.raises(ValueError, match="slip must be in"):
        tm.drive_wheel(world, 1.0)


# ---- scene errors name the key -------------------------------------------------------------------

def test_a_travel_past_the_bed_or_a_step_past_the_limit_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        tm.main(["--only", "wheel", "--travel", "0.3", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "--travel: must be in (0, 0.14] m" in capsys.readouterr().err
    assert tm.wheel_room(2) == pytest.approx(tm.wheel_room(1) + 0.3)
    with pytest.raises(SystemExit) as exc:
        tm.main(["--only", "wheel", "--dt", "2e-4", "--substeps", "1", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "exceeds the stable limit" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_the_control_period_stays_half_a_millisecond_at_another_dt():
    assert [tm.control_steps_for(dt) for dt in (5e-5, 2.5e-5, 1e-4, 2e-4, 1e-3)] == [10, 20, 5, 3, 1]


def test_a_tool_that_is_missing_or_wrong_is_named_by_its_key():
    raw = tm.read_scene(tm.WHEEL_SCENE)
    i, _ = tm.collider_entry(raw, "wheel", "cylinder")
    with pytest.raises(SceneError, match=r"colliders: the scene has no collider named 'plate_narrow'"):
        tm.collider_entry(raw, "plate_narrow", "box")
    with pytest.raises(SceneError, match=rf"colliders\[{i}\]\.shape: wheel must be a box, got cylinder"):
        tm.collider_entry(raw, "wheel", "box")
    raw["colliders"][i]["mode"] = "static"
    with pytest.raises(SceneError, match=rf"colliders\[{i}\]\.mode: wheel must be kinematic, got static"):
        tm.collider_entry(raw, "wheel", "cylinder")
    raw["colliders"] = [c for c in raw["colliders"] if c["name"] != "wall_x_max"]
    with pytest.raises(SceneError, match="no collider named 'wall_x_max'"):
        tm.box_inside(raw)
    raw = tm.read_scene(tm.PLATE_SCENE)
    raw["material"]["model"] = "linear"
    with pytest.raises(SceneError, match="material.model"):
        peer.material_of(raw)


def test_the_box_is_the_walls_inner_faces():
    (x0, x1), (y0, y1), (z0, _) = tm.box_inside(tm.read_scene(tm.PLATE_SCENE))
    assert (x0, x1, y0, y1, z0) == pytest.approx((-0.15, 0.15, -0.06, 0.06, 0.0))
    positions, radii = tm.bed_grains(tm.BED_FILE)
    assert (positions[:, 0] - radii).min() > x0 - 1e-3 and (positions[:, 0] + radii).max() < x1 + 1e-3
    assert (positions[:, 2] - radii).min() > z0 - 1e-3


# ---- the fits and the peer's meshes --------------------------------------------------------------

def test_bekkers_fit_recovers_a_known_soil():
    n, k_c, k_phi = 0.8, 2.0e3, 4.0e5
    z = np.linspace(0.001, 0.02, 60)
    runs = []
    for name, b in (("narrow", 0.04), ("wide", 0.08)):
        run = tm.PlateRun(name, b, 0.09, 0.0)
        run.sinkage, run.pressure = list(z), list((k_c / b + k_phi) * z ** n)
        runs.append(run)
    fit = tm.fit_bekker(runs)
    assert fit["n"] == pytest.approx(n, rel=1e-9)
    assert fit["k_c"] == pytest.approx(k_c, rel=1e-6) and fit["k_phi"] == pytest.approx(k_phi, rel=1e-6)
    assert fit["r2"] == pytest.approx(1.0)
    n1, k1, r2 = tm.fit_power(z, runs[0].pressure)
    assert (n1, k1, r2) == pytest.approx((n, k_c / 0.04 + k_phi, 1.0), rel=1e-9)
    with pytest.raises(ValueError, match="fewer than 3 samples"):
        tm.fit_power([0.0, 0.001], [0.0, 1.0])


def closed_and_outward(v: np.ndarray, t: np.ndarray) -> float:
    """The signed volume of a triangle mesh, after checking every edge is shared by exactly two
    triangles running it in opposite directions (closed, consistently wound)."""
    edges = {}
    for a, b, c in t:
        for e in ((a, b), (b, c), (c, a)):
            edges[e] = edges.get(e, 0) + 1
    assert all(n == 1 for n in edges.values())
    assert all(edges.get((b, a)) == 1 for a, b in edges)
    return float(sum(np.dot(v[a], np.cross(v[b], v[c])) for a, b, c in t) / 6.0)


def test_the_peers_plate_and_wheel_meshes_are_closed_and_face_outward(tmp_path):
    v, t = peer.box_mesh((0.04, 0.09, 0.01))
    assert closed_and_outward(v, t) == pytest.approx(0.04 * 0.09 * 0.01, rel=1e-9)
    v, t = peer.cylinder_mesh(0.05, 0.04, segments=90)
    polygon = 0.5 * 90 * 0.05 ** 2 * np.sin(2 * np.pi / 90)  # the inscribed 90-gon's area
    assert closed_and_outward(v, t) == pytest.approx(polygon * 0.04, rel=1e-9)
    assert np.ptp(v[:, 1]) == pytest.approx(0.04) and np.abs(v[:, [0, 2]]).max() == pytest.approx(0.05)
    text = peer.write_obj(tmp_path / "w.obj", v, t).read_text()
    assert text.count("\nv ") + text.startswith("v ") == len(v) and text.count("\nf ") == len(t)


def test_the_peers_report_is_written_where_warp_is_not_installed(tmp_path):
    """DEME runs on a GPU machine that may have no Warp: its figures must still reach a file."""
    import json
    import subprocess
    import sys
    code = f"""
import sys
sys.modules["warp"] = None  # import warp now fails, as where it is not installed
from pathlib import Path
from impetus_ros.bench import terramechanics as tm
w = tm.WheelRun(slip=0.3, speed=0.1, spin=2.86, load=4.0, drawbar_pull=-1.0, torque=0.04, sinkage=0.015,
                sinkage_static=0.014, vertical_force=4.0, sim_time=0.9, wall_time=30.0)
text = tm.report("a card, DEME 3.0.19", "cmd", 1.0, 3132, 5e-5, 1, None, None, [w])
tm.write_files(Path({str(tmp_path)!r}), "peer", text, {{"code": "DEME"}}, None, None, [w])
"""
    env = {"IMPETUS_COMMIT": "abc1234", "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=tm.REPO, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "commit abc1234" in (tmp_path / "peer.md").read_text()
    assert json.loads((tmp_path / "peer.json").read_text())["wheels"][0]["drawbar_pull"] == -1.0
