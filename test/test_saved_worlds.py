"""Saved worlds: a world loaded from its file continues bit for bit as the one that saved it (CPU,
float32 and float64, with contact history, the cell order, bodies, a moving collider and more
than one material), reset returns to the saved state, and bad files are refused with the reason."""
import json
import zipfile

import numpy as np
import pytest

from impetus_ros.physics import World
from impetus_ros.physics.snapshot import SnapshotError, device_arrays_nbytes


def scene(precision: str) -> dict:
    return {
        "world": {"dt": 2e-4, "precision": precision, "device": "cpu", "seed": 4, "max_separation_speed": 1.0},
        "material": {"stiffness": 3e3, "restitution": 0.4, "friction": 0.5, "rolling_friction": 0.05,
                     "density": 1000.0},
        "materials": {"heavy": {"density": 3000.0, "friction": 0.3}},
        "planes": [{"normal": [0, 0, 1]}],
        "particles": [{"block": {"lower": [-0.04, -0.04, 0.0], "upper": [0.04, 0.04, 0.05], "radius": 0.005,
                                 "jitter": 0.3}},
                      {"block": {"lower": [-0.04, -0.04, 0.05], "upper": [0.04, 0.04, 0.07], "radius": 0.005,
                                 "jitter": 0.3, "material": "heavy"}}],
        "bodies": [{"box": {"size": [0.03, 0.02, 0.02], "sphere_radius": 0.005}, "position": [0.0, 0.0, 0.1],
                    "material": "heavy"}],
        "colliders": [{"name": "rake", "shape": {"capsule": {"radius": 0.006, "length": 0.04}},
                       "position": [-0.06, 0.0, 0.02], "orientation": [0.7071068, 0, 0, 0.7071068],
                       "mode": "kinematic"}],
    }


def everything(w: World) -> dict:
    out = {k: v.copy() for k, v in w.state().items()}
    if w.bodies is not None:
        out.update({f"body_{k}": v for k, v in w.bodies.state().items()})
    out["open"] = sorted((repr(k), tuple(s.tolist()), None if r is None else tuple(r.tolist()))
                         for k, (s, r) in w.open_contacts().items())
    if "rake" in w.collider_names:
        out["rake"] = np.concatenate(w.collider_pose("rake"))
    out["time"], out["steps"], out["substeps"] = w.time, w.steps, w.substeps
    return out


def assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            assert a[k] == b[k], k


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_a_loaded_world_continues_bit_for_bit(tmp_path, precision):
    w = World.from_scene(scene(precision))
    w.set_collider_pose("rake", [-0.06, 0.0, 0.02], velocity=[0.2, 0.0, 0.0])
    w.step(150)  # the pile falls, the cell order has sorted it, the rake has started through it
    assert w.open_contacts() and w.solver.cell_order.permuted
    path = w.save_state(tmp_path / "bed.npz")
    loaded = World.from_state(path)
    for n in (1, 37, 100):  # across list rebuilds, reorders and the rake's motion
        w.step(n)
        loaded.step(n)
        assert_same(everything(w), everything(loaded))
    assert w.stats() == loaded.stats()


def test_reset_returns_to_the_saved_world(tmp_path):
    w = World.from_scene(scene("float32"))
    w.step(60)
    saved = everything(w)
    loaded = World.from_state(w.save_state(tmp_path / "bed.npz"))
    loaded.step(40)
    loaded.reset()
    assert_same(everything(loaded), saved)
    w.step(25)
    loaded.step(25)
    assert_same(everything(loaded), everything(w))


def test_the_file_is_the_state_and_little_more(tmp_path):
    w = World.from_scene(scene("float32"))
    w.step(5)
    path = w.save_state(tmp_path / "bed.npz")
    with zipfile.ZipFile(path) as z:
        names = {n.removesuffix(".npy") for n in z.namelist()}
    assert {"format", "version", "meta", "scene/raw", "device/history.spring", "device/a.x"} <= names
    device_bytes = device_arrays_nbytes(w)
    assert path.stat().st_size < 1.2 * device_bytes  # the device arrays, and radius and mass in float64


def test_the_neighbour_list_is_saved_particle_by_particle(tmp_path):
    """The device keeps the list [entry, particle]; files hold it [particle, entry], as files
    always have, so a file from before the device's layout changed loads the same list."""
    w = World.from_scene(scene("float32"))
    w.step(20)
    nb = w.solver.neighbours
    path = w.save_state(tmp_path / "bed.npz")
    with np.load(path) as z:
        entries = {k: z[k] for k in z.files}
    rows = entries["device/list.items"]
    assert rows.shape == (w.model.n_all, nb.capacity) and nb.capacity != w.model.n_all
    assert rows.flags.c_contiguous  # row by row in the file too, as a reader that ignores numpy's flag reads it
    np.testing.assert_array_equal(rows, nb.items.numpy().T)
    listed = entries["device/list.count"]
    i = int(np.argmax(np.minimum(listed, nb.capacity)))  # a particle with partners
    assert listed[i] > 0 and set(rows[i, :listed[i]].tolist()) <= set(range(w.model.n_all))
    np.testing.assert_array_equal(World.from_state(path).solver.neighbours.items.numpy(), nb.items.numpy())
    entries["device/list.items"] = np.ascontiguousarray(rows.T)  # the device's layout is not the file's
    np.savez(tmp_path / "device_layout.npz", **entries)
    n, cap = w.model.n_all, nb.capacity
    with pytest.raises(SnapshotError, match=r"device/list\.items is missing or has another shape "
                                            rf"\(\({cap}, {n}\) for \({n}, {cap}\)\)"):
        World.from_state(tmp_path / "device_layout.npz")


def test_the_same_run_saves_the_same_bytes(tmp_path):
    """Every array a saved world holds is the run's own, placeholders too (rolling resistance off:
    one-entry rolling springs, moved by each reorder): two runs of one scene save the same."""
    sc = scene("float32")
    sc["material"]["rolling_friction"] = 0.0
    saved = []
    for k in range(2):
        w = World.from_scene(sc)
        w.step(150)
        assert w.solver.cell_order.permuted and not w.solver.history.rolling
        with np.load(w.save_state(tmp_path / f"run{k}.npz")) as z:
            saved.append({name: z[name].tobytes() for name in z.files if name.startswith("device/")})
        del w
        [np.full(4096, np.nan, np.float32) for _ in range(64)]  # memory a fresh array could reuse
    assert saved[0].keys() == saved[1].keys() and "device/history.pair_roll" in saved[0]
    assert [k for k in saved[0] if saved[0][k] != saved[1][k]] == []


def test_bad_files_are_refused_with_the_reason(tmp_path):
    w = World.from_scene(scene("float32"))
    good = w.save_state(tmp_path / "bed.npz")
    data = good.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(SnapshotError, match=r"cut\.npz: not a readable saved world \(truncated or damaged\)"):
        World.from_state(tmp_path / "cut.npz")
    np.savez(tmp_path / "other.npz", position=np.zeros((3, 3)))
    with pytest.raises(SnapshotError, match=r"other\.npz: not a saved impetus world"):
        World.from_state(tmp_path / "other.npz")
    with np.load(good) as z:
        entries = {k: z[k] for k in z.files}
    entries["version"] = np.array(99)
    np.savez(tmp_path / "newer.npz", **entries)
    with pytest.raises(SnapshotError, match=r"newer\.npz: saved by a newer impetus_ros \(format version 99"):
        World.from_state(tmp_path / "newer.npz")
    with pytest.raises(SnapshotError, match=r"missing\.npz: no such file"):
        World.from_state(tmp_path / "missing.npz")
    for bad, why in ((tmp_path, "not a regular file"), (tmp_path / "no" / "bed.npz", "no such directory")):
        with pytest.raises(OSError, match=why):
            w.save_state(bad)
    assert good.read_bytes() == data  # nothing written over


def test_a_faulted_world_is_not_saved(tmp_path):
    w = World.from_scene(scene("float32"))
    w.stepper.fault = (3, 0, 1)
    with pytest.raises(ValueError, match="faulted"):
        w.save_state(tmp_path / "bad.npz")
    assert not (tmp_path / "bad.npz").exists()
    json.dumps(w.scene.raw)  # a scene mapping is JSON


def bed_file(tmp_path):
    """A small bed settled 0.1 s on its floor (no bodies, no colliders), saved."""
    s = scene("float32")
    del s["bodies"], s["colliders"]
    w = World.from_scene(s)
    w.step(500)
    return w, w.save_state(tmp_path / "bed.npz")


def test_a_scene_starts_from_a_saved_bed(tmp_path):
    w, path = bed_file(tmp_path)
    s = scene("float32")
    del s["particles"], s["bodies"]
    s["world"]["initial_state"] = "bed.npz"  # relative to the scene file
    s["material"]["restitution"] = 0.2  # may differ: damping, not the overlaps the bed rests on
    (tmp_path / "run.yaml").write_text(json.dumps(s))
    run = World.from_scene(tmp_path / "run.yaml")
    assert run.started_from == str(path) and run.time == 0.0 and run.steps == 0
    assert run.restitution == 0.2 and run.collider_names == ["rake"]
    np.testing.assert_array_equal(run.positions(), w.positions())
    assert everything(run)["open"] == everything(w)["open"]  # the bed's springs, not a fresh start
    run.step(20)
    run.reset()  # back to the bed
    np.testing.assert_array_equal(run.positions(), w.positions())
    # a world saved from it needs no bed file
    again = run.save_state(tmp_path / "again.npz")
    path.unlink()
    np.testing.assert_array_equal(World.from_state(again).positions(), w.positions())


@pytest.mark.parametrize("change,match", [
    (lambda s: s["material"].update(stiffness=6e3),
     r"^material\.stiffness: 6000 differs from the saved world's 3000 \(world\.initial_state\)"),
    (lambda s: s["materials"]["heavy"].update(density=2000.0),
     r"^materials\.heavy\.density: 2000 differs from the saved world's 3000"),
    (lambda s: s["world"].update(precision="float64"),
     r"^world\.precision: float64, but the saved world \(world\.initial_state\) ran float32"),
    (lambda s: s.update(planes=[]), r"^planes: differ from the saved world's"),
    (lambda s: s.update(particles=[{"position": [0, 0, 1], "radius": 0.01}]),
     r"^particles: comes from world\.initial_state"),
    (lambda s: s["world"].update(initial_state="nope.npz"), r"^world\.initial_state: .*nope\.npz: no such file"),
])
def test_a_scene_that_does_not_fit_its_bed_is_refused(tmp_path, change, match):
    _, path = bed_file(tmp_path)
    s = scene("float32")
    del s["particles"], s["bodies"], s["colliders"]
    s["world"]["initial_state"] = str(path)
    change(s)
    from impetus_ros.physics.scene import SceneError
    with pytest.raises(SceneError, match=match):
        World.from_scene(s)


def bed_scene_dict(path) -> dict:
    s = scene("float32")
    del s["particles"], s["bodies"], s["colliders"]
    s["world"]["initial_state"] = str(path)
    return s


def test_a_bed_runs_with_rolling_friction_or_a_pair_it_did_not_have(tmp_path):
    s = scene("float32")
    s["material"]["rolling_friction"] = 0.0
    del s["colliders"]
    s["bodies"][0]["material"] = {"friction": 0.9}  # a body's own material comes with the bed
    w = World.from_scene(s)
    w.step(100)
    path = w.save_state(tmp_path / "bed.npz")
    for change in ({"rolling_friction": 0.1}, {}):
        b = bed_scene_dict(path)
        b["material"].update({"rolling_friction": 0.0, **change})
        b["material_pairs"] = [{"materials": ["default", "heavy"], "friction": 0.2}]
        run = World.from_scene(b)
        np.testing.assert_array_equal(run.positions(), w.positions())
        assert run.body_count == 1
        run.step(10)


def test_a_dict_scene_with_numpy_numbers_is_saved(tmp_path):
    s = scene("float32")
    s["world"]["dt"] = np.float32(2e-4)
    s["bodies"][0]["position"] = [np.float64(0.0), np.float32(0.0), np.float64(0.1)]
    w = World.from_scene(s)
    w.step(3)
    path = w.save_state(tmp_path / "bed.npz")
    assert World.from_state(path).steps == 3
    assert oct(path.stat().st_mode & 0o077) != "0o0"  # readable beside its owner, as open() would make it


def test_a_dict_scene_s_mesh_is_found_again_from_anywhere(tmp_path, monkeypatch):
    """A scene mapping read with base_dir (its mesh file relative to it) saved and loaded with the
    working directory elsewhere: the file says where the mesh was found."""
    from pathlib import Path

    from impetus_ros.physics import load_scene
    config = Path(__file__).parents[1] / "config"
    raw = {"world": {"gravity": [0, 0, -9.81], "dt": 1e-4}, "particles": [{"position": [0, 0, 0.2], "radius": 0.01}],
           "colliders": [{"name": "scoop", "shape": {"mesh": {"file": "meshes/scoop.stl"}}, "position": [0, 0, 0],
                          "mode": "kinematic"}]}
    monkeypatch.chdir(tmp_path)
    w = World.from_scene(load_scene(raw, base_dir=config))
    w.step(2)
    path = w.save_state(tmp_path / "with_mesh.npz")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    back = World.from_state(path)
    assert back.steps == 2 and back.collider_names == ["scoop"]


def test_a_saved_world_carries_its_mesh_files(tmp_path):
    """The mesh file gone, or changed, after the save: the world loads with the mesh it had."""
    import shutil
    from pathlib import Path

    mesh = tmp_path / "meshes" / "scoop.stl"
    mesh.parent.mkdir()
    shutil.copy(Path(__file__).parents[1] / "config" / "meshes" / "scoop.stl", mesh)
    scene_file = tmp_path / "scene.yaml"
    scene_file.write_text(
        "world: {gravity: [0, 0, -9.81], dt: 1.0e-4}\n"
        "particles: [{position: [0.0, 0.0, 0.2], radius: 0.01}]\n"
        "colliders: [{name: scoop, shape: {mesh: {file: meshes/scoop.stl}}, position: [0, 0, 0], mode: kinematic}]\n")
    w = World.from_scene(scene_file)
    w.step(3)
    path = w.save_state(tmp_path / "with_mesh.npz")
    before = w.collider_specs[-1].vertices.copy()
    mesh.write_text("solid nothing\nendsolid nothing\n")  # changed: no triangles now
    back = World.from_state(path)
    np.testing.assert_array_equal(back.collider_specs[-1].vertices, before)
    mesh.unlink()
    w.step(5)
    back.step(5)
    assert_same(everything(w), everything(back))  # and it continues as the world that saved it


def test_a_mesh_file_that_cannot_be_read_at_save_is_said_before_writing(tmp_path):
    from pathlib import Path

    mesh = tmp_path / "cube.stl"
    mesh.write_bytes((Path(__file__).parents[1] / "test" / "data" / "cube_mesh.stl").read_bytes())
    raw = {"world": {"gravity": [0, 0, -9.81], "dt": 1e-4}, "particles": [{"position": [0, 0, 0.3], "radius": 0.01}],
           "colliders": [{"name": "cube", "shape": {"mesh": {"file": str(mesh)}}, "position": [0, 0, 0],
                          "mode": "kinematic"}]}
    w = World.from_scene(raw)
    mesh.unlink()
    with pytest.raises(SnapshotError, match="its mesh file .*cube.stl cannot be read"):
        w.save_state(tmp_path / "bed.npz")
    assert not list(tmp_path.glob("*.npz")) and not list(tmp_path.glob(".*tmp"))


def with_dims(masks):
    return lambda e: e.__setitem__("device/list.dims", np.array([masks], dtype=np.int32))


@pytest.mark.parametrize("damage,match", [
    (lambda e: e.pop("device/a.v"), r"not a whole saved world"),
    (lambda e: e.__setitem__("particles/mass", np.zeros_like(e["particles/mass"])), r"particles/mass\[0\] = 0"),
    (lambda e: e.__setitem__("device/order.ids", np.zeros_like(e["device/order.ids"])), r"not a permutation"),
    (lambda e: e.__setitem__("device/material", np.full_like(e["device/material"], 7)), r"outside the file's 2"),
    (lambda e: e.__setitem__("meta", np.array(json.dumps({**json.loads(str(e["meta"])), "time": float("nan")}))),
     r"time nan"),
    (lambda e: e.__setitem__("meta", np.array("[1, 2]")), r"meta is not a mapping"),
    # a table split that would share a cell's neighbours' buckets, or index past the table
    *((with_dims(m), r"list.dims .* does not split")
      for m in ([1, 1, 1], [0, 0, 0], [-1, -1, -1], [5, 5, 5], [2047, 2047, 2047], [3, 3, 3])),
])
def test_a_damaged_file_is_refused_with_the_reason(tmp_path, damage, match):
    w = World.from_scene(scene("float32"))
    w.step(5)
    good = w.save_state(tmp_path / "bed.npz")
    with np.load(good) as z:
        entries = {k: z[k] for k in z.files}
    damage(entries)
    np.savez(tmp_path / "bad.npz", **entries)
    with pytest.raises(SnapshotError, match=match):
        World.from_state(tmp_path / "bad.npz")


def test_a_file_without_the_tables_split_loads_and_continues(tmp_path):
    """A file from before the list's fitted table: loaded, the table keeps the fit the world was
    made with (to the saved particles) and it steps as the world that saved it (the split only
    orders storage, never the contacts)."""
    w = World.from_scene(scene("float32"))
    w.step(5)
    good = w.save_state(tmp_path / "bed.npz")
    with np.load(good) as z:
        entries = {k: z[k] for k in z.files if k != "device/list.dims"}
    np.savez(tmp_path / "old.npz", **entries)
    back = World.from_state(tmp_path / "old.npz")
    assert back.solver.neighbours.grid.accepts(back.solver.neighbours.grid.dims.numpy())
    w.step(5)
    back.step(5)
    np.testing.assert_allclose(back.positions(), w.positions(), atol=1e-6)


def test_a_file_with_one_wrench_sum_a_collider_loads_with_the_same_wrench(tmp_path):
    """A file from before the wrench sums had lanes: one sum a collider, loaded into lane 0; the
    collider's next averaged wrench is the one the world that saved it reads."""
    w = World.from_scene(scene("float32"))
    w.set_collider_pose("rake", [-0.06, 0.0, 0.02], velocity=[0.2, 0.0, 0.0])
    w.step(150)
    w.collider_wrench("rake")
    w.step(20)  # sums the next read averages, from many lanes
    good = w.save_state(tmp_path / "bed.npz")
    with np.load(good) as z:
        entries = {k: z[k] for k in z.files}
    for key in ("device/colliders.impulse", "device/colliders.moment"):
        assert entries[key].ndim == 3 and np.count_nonzero(entries[key].any(axis=2)) > 1
        entries[key] = entries[key].sum(axis=1)  # the old layout
    np.savez(tmp_path / "old.npz", **entries)
    back = World.from_state(tmp_path / "old.npz")
    force, torque = w.collider_wrench("rake")
    assert np.linalg.norm(force) > 0  # the rake is in the pile
    for a, b in zip(back.collider_wrench("rake"), (force, torque)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
