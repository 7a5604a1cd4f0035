"""Saved worlds: one .npz file (numpy's zip of arrays, read without pickle) holding everything a
world needs to go on — the scene it came from, the particles' and bodies' state as the device
keeps it (storage order, contact history, the neighbour list's build positions), the colliders'
poses, the settings, time and step count — so a world loaded on the same device and precision
continues bit for bit as the one that saved.

Entries (all numpy arrays; strings are 0-d unicode arrays):
  format, version             "impetus_world", FORMAT_VERSION
  meta                        JSON: time, steps, the settings, the stepper's substep state,
                              where the step kernel's collider code is (collider_calls.py)
  scene/raw, scene/base_dir   the scene's mapping as JSON (mesh files are found from base_dir)
  scene/mesh_files, scene/mesh/<k>   JSON: the absolute path of each mesh file it names; file k's
                              bytes (uint8), read in their place when the world is loaded
  scene/materials             JSON: the default and named materials and pairs as the world has them
  particles/*                 the loose particles' radius and mass (float64, as the scene made them)
                              and material, in particle order
  bodies/*                    each body's state in the scene's frame
  device/<name>               every array the step reads and writes, as the device holds it
  colliders/*                 poses, velocities and wrench sums (float64, host)
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import warp as wp

from . import limits
from .faults import NO_FAULT
from .model import owning_array
from .neighbours.cell_order import slots_of
from .scene import SceneError, load_scene
from .scene.mesh_file import embedded
from .scene.materials import Material, PairRule, is_material_name

FORMAT = "impetus_world"
FORMAT_VERSION = 1


class SnapshotError(ValueError):
    """A file that is not a saved world this version can load (the message says why)."""


# What a file damaged past read()'s checks can make go wrong while it is turned into a world
DAMAGE = (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError, AttributeError, RuntimeError)


@contextlib.contextmanager
def refusals(path, bed: bool):
    """Whatever a saved world's file makes go wrong inside, as one error naming it: SnapshotError
    (World.from_state), or SceneError at world.initial_state (a scene's bed)."""
    try:
        yield
    except (SnapshotError, SceneError) as exc:
        if bed:
            raise SceneError(f"world.initial_state: {exc}") from None
        if isinstance(exc, SnapshotError):
            raise
        raise SnapshotError(f"{path}: {exc}") from None
    except DAMAGE as exc:
        why = f"{path}: not a whole saved world ({type(exc).__name__}: {str(exc)[:200]})"
        raise (SceneError(f"world.initial_state: {why}") if bed else SnapshotError(why)) from None


def _device_arrays(world) -> dict[str, wp.array]:
    """Every device array whose value the next step depends on, by a stable name."""
    st, solver, model = world.stepper, world.solver, world.model
    c, h = model.constants, solver.history
    out = {"a.x": st.a.x, "a.v": st.a.v, "a.w": st.a.w, "a.q": st.a.q, "a.ncontact": st.a.ncontact,
           "a.stale": st.a.stale, "a.clock": st.a.clock, "b.stale": st.b.stale, "b.clock": st.b.clock,
           "radius": c.radius, "inv_mass": c.inv_mass, "inv_inertia": c.inv_inertia,
           "inv_mass_t": c.inv_mass_t, "material": c.material, "penetration": solver.penetration,
           "history.key": h.key, "history.spring": h.spring, "history.roll": h.roll,
           "history.full": h.full, "history.pair_spring": h.pair_spring, "history.pair_roll": h.pair_roll,
           "history.pair_held": h.pair_held}
    if solver.cell_order is not None:
        out["order.ids"] = solver.cell_order.ids
    if solver.neighbours is not None:
        out["list.x_built"] = solver.neighbours.x_built
        out["list.count"] = solver.neighbours.count  # the entries the listed contacts' histories are at
        out["list.items"] = solver.neighbours.items
        out["list.builds"] = solver.neighbours.builds
        out["list.dims"] = solver.neighbours.grid.dims
    if model.bodies is not None:
        out.update({f"bodies.{name}": a for name, a in model.bodies.device_state().items()})
    if model.colliders.count:
        out["colliders.impulse"] = model.colliders.impulse_d
        out["colliders.moment"] = model.colliders.moment_d
    return out


def device_arrays_nbytes(world) -> int:
    """Bytes of the device arrays a saved world holds (each buffer once: four of them are columns
    of one)."""
    owners = {id(o): o for o in map(owning_array, _device_arrays(world).values())}
    return sum(o.capacity for o in owners.values())


def _materials_json(scene) -> str:
    return json.dumps({"default": dataclasses.asdict(scene.material(0)),
                       "named": [dataclasses.asdict(m) for m in scene.materials],
                       "pairs": [dataclasses.asdict(r) for r in scene.material_pairs]})


def _plain(value):
    """JSON for the numpy values a dict scene may hold (load_scene takes them)."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    raise TypeError(f"a scene value of type {type(value).__name__} cannot be saved")


def check_writable(path: str | Path) -> Path:
    """The absolute path, once it is known a file can be written there (a directory that exists
    and takes a file; the path itself not a directory or a device): before any work is done."""
    p = Path(path).expanduser().absolute()
    if p.exists() and not p.is_file():
        raise OSError(f"{p}: not a regular file (a directory or a device)")
    if not p.parent.is_dir():
        raise OSError(f"{p.parent}: no such directory")
    try:
        with tempfile.NamedTemporaryFile(dir=p.parent, prefix=".impetus-", suffix=".tmp"):
            pass
    except OSError as exc:
        raise OSError(f"{p.parent}: cannot write there ({exc.strerror or exc})") from None
    return p


def save(world, path: str | Path) -> Path:
    """Write ``world`` to ``path`` (written beside it, then renamed: a failed write leaves any
    earlier file whole). ValueError for a world that faulted."""
    if world.stepper.fault != NO_FAULT:
        raise ValueError("the world has faulted: its state cannot be trusted, so it is not saved "
                         "(reset it first)")
    target = check_writable(path)
    scene, st = world.scene, world.stepper
    cols = world.colliders
    host = cols.host_state()
    meta = {"time": world.time, "steps": world.steps, "device": world.device, "precision": world.precision,
            "dt": world.dt, "restitution": world.restitution, "friction": world.friction,
            "gravity": [float(g) for g in world.gravity], "stepper": st.host_state(),
            "permuted": bool(world.solver.cell_order is not None and world.solver.cell_order.permuted),
            "count": world.count, "n_all": world.model.n_all, "bodies": world.body_count,
            "colliders": cols.count, "collider_set": host["set"],
            "collider_taken_time": [float(t) for t in host["taken_time"]],
            "colliders_out_of_line": world.solver.colliders_out_of_line(st.a)}
    entries = {"format": np.array(FORMAT), "version": np.array(FORMAT_VERSION),
               "meta": np.array(json.dumps(meta)),
               "scene/raw": np.array(json.dumps(scene.raw, default=_plain)),
               "scene/base_dir": np.array(str(_base_dir(scene))),
               "scene/materials": np.array(_materials_json(scene))}
    meshes = mesh_files(scene)
    entries["scene/mesh_files"] = np.array(json.dumps(list(meshes)))
    for k, data in enumerate(meshes.values()):
        entries[f"scene/mesh/{k}"] = np.frombuffer(data, dtype=np.uint8)
    entries["particles/radius"], entries["particles/mass"] = world.radius, world.mass  # float64, as built
    if world.model.constants.per_particle_material:
        entries["particles/material"] = world.particle_materials()
    if world.body_count:
        for key, value in world.bodies.state().items():
            entries[f"bodies/{key}"] = value
    for name, array in _device_arrays(world).items():
        entries[f"device/{name}"] = np.ascontiguousarray(array.numpy().T) if name in _TRANSPOSED else array.numpy()
    for name in ("x", "q", "v", "w", "taken", "last_wrench"):
        entries[f"colliders/{name}"] = host[name]
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **entries)
        os.chmod(tmp, _mode_for(target))  # mkstemp's 0600 would keep others from reading a bed
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _mode_for(target: Path) -> int:
    """The file's own mode when it is replaced, else what open() would give a new one."""
    if target.exists():
        return target.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def mesh_files(scene) -> dict[str, bytes]:
    """{absolute path: bytes} of every mesh file the scene's colliders and bodies were built from
    (their specs hold the paths as resolved), so a saved world needs none of them to load
    (SnapshotError for one that cannot be read now)."""
    paths = [c.params["file"] for c in scene.colliders if c.kind == "mesh"]
    if scene.bodies is not None:
        paths += [s.params["file"] for s in scene.bodies.shapes if s.kind == "mesh"]
    found = {}
    for path in dict.fromkeys(paths):
        try:
            found[path] = Path(path).read_bytes()
        except OSError as exc:
            raise SnapshotError(f"cannot save the world: its mesh file {path} cannot be read "
                                f"({exc.strerror or exc})") from None
    return found


def _embedded_meshes(data: dict) -> dict[str, bytes]:
    """The mesh files a saved world carries (none in a file saved before they were)."""
    try:
        names = json.loads(str(data["scene/mesh_files"])) if "scene/mesh_files" in data else []
    except ValueError:
        names = None
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise SnapshotError("not a whole saved world (scene/mesh_files is not a list of paths)")
    out = {}
    for k, name in enumerate(names):
        b = data.get(f"scene/mesh/{k}")
        if b is None or b.dtype != np.uint8 or b.ndim != 1:
            raise SnapshotError(f"not a whole saved world (scene/mesh/{k}, the bytes of {name}, is missing "
                                f"or not bytes)")
        out[name] = b.tobytes()
    return out


def _base_dir(scene) -> Path:
    if scene.base_dir is not None:  # what its relative paths were read from, a dict's too
        return scene.base_dir
    source = Path(scene.source)
    return source.absolute().parent if scene.source != "<dict>" and source.exists() else Path.cwd()


def read(path: str | Path) -> dict[str, np.ndarray]:
    """The file's entries; SnapshotError for anything but a whole saved world of this version."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise SnapshotError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise SnapshotError(f"{p}: a directory, not a saved world") from None
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, TypeError, AttributeError) as exc:
        why = ("truncated or damaged" if isinstance(exc, (zipfile.BadZipFile, EOFError))
               else "not an .npz archive" if isinstance(exc, (ValueError, TypeError, AttributeError))
               else str(exc)[:200])
        raise SnapshotError(f"{p}: not a readable saved world ({why})") from None
    if not isinstance(data, dict):
        raise SnapshotError(f"{p}: not a readable saved world (not an .npz archive)")
    if data.get("format") is None or data["format"].shape != () or str(data["format"]) != FORMAT:
        raise SnapshotError(f"{p}: not a saved impetus world (an .npz without format = {FORMAT!r})")
    v = data.get("version")
    version = int(v) if v is not None and v.shape == () and v.dtype.kind in "iu" else -1
    if version < 0:
        raise SnapshotError(f"{p}: not a saved impetus world (no format version it can read)")
    if version != FORMAT_VERSION:
        newer = "a newer" if version > FORMAT_VERSION else "an older"
        raise SnapshotError(f"{p}: saved by {newer} impetus_ros (format version {version}; this one "
                            f"reads {FORMAT_VERSION})")
    missing = [k for k in ("meta", "scene/raw", "scene/base_dir", "scene/materials", "particles/radius",
                           "particles/mass", "device/a.x") if k not in data]
    if missing:
        raise SnapshotError(f"{p}: not a whole saved world (no {', '.join(missing)})")
    try:
        for k in ("meta", "scene/raw", "scene/materials"):
            json.loads(str(data[k]))
    except ValueError:
        raise SnapshotError(f"{p}: not a whole saved world ({k} is not JSON)") from None
    _check_values(data, p)
    return data


def _check_values(data: dict, p: Path):
    """What a damaged or hand-made file could hold that would step wrongly instead of failing."""
    meta = json.loads(str(data["meta"]))
    if not isinstance(meta, dict):
        raise SnapshotError(f"{p}: not a whole saved world (meta is not a mapping)")
    n = meta.get("count")
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise SnapshotError(f"{p}: not a whole saved world (meta.count {n!r})")
    t = meta.get("time")
    if not isinstance(t, (int, float)) or not np.isfinite(t):
        raise SnapshotError(f"{p}: not a whole saved world (time {t!r})")
    for key, rule in (("radius", limits.RADIUS), ("mass", limits.MASS)):
        v = data[f"particles/{key}"]
        if v.shape != (n,) or v.dtype.kind != "f":
            raise SnapshotError(f"{p}: particles/{key} has shape {v.shape}, dtype {v.dtype}: not {n} values")
        bad = ~np.isfinite(v) | (v < rule.lo) | (v > rule.hi)
        if bad.any():
            i = int(np.argmax(bad))
            raise SnapshotError(f"{p}: particles/{key}[{i}] = {v[i]:g} is outside {rule.text()}")
    ids = data.get("device/order.ids")
    if meta.get("permuted") and (ids is None or not np.array_equal(np.sort(ids), np.arange(n))):
        raise SnapshotError(f"{p}: device/order.ids is not a permutation of the {n} particles")
    mats = json.loads(str(data["scene/materials"]))
    count = 1 + len(mats.get("named", [])) if isinstance(mats, dict) else 1
    for key in ("particles/material", "device/material"):
        m = data.get(key)
        if m is not None and m.size > 1 and (m.dtype.kind not in "iu" or m.min() < 0 or m.max() >= count):
            raise SnapshotError(f"{p}: {key} names materials outside the file's {count}")


def scene_of(data: dict, path: str | Path):
    """The saved world's Scene: its file's mapping, its materials as the world had them, and
    its particles and bodies as they were when saved."""
    raw = json.loads(str(data["scene/raw"]))
    with embedded(_embedded_meshes(data)):  # its meshes as they were saved, wherever the files are now
        scene = load_scene(raw, base_dir=Path(str(data["scene/base_dir"])))
    mats = json.loads(str(data["scene/materials"]))
    d = mats["default"]
    scene = dataclasses.replace(
        scene, restitution=d["restitution"], friction=d["friction"], stiffness=d["stiffness"],
        density=d["density"], contact_model=d["model"], tangential_stiffness_ratio=d["tangential_stiffness_ratio"],
        youngs_modulus=d["youngs_modulus"], poisson_ratio=d["poisson_ratio"], rolling_friction=d["rolling_friction"],
        materials=tuple(Material(**m) for m in mats["named"]),
        material_pairs=tuple(PairRule(**r) for r in mats["pairs"]))
    p = {k.split("/", 1)[1]: v for k, v in data.items() if k.startswith("particles/")}
    meta = json.loads(str(data["meta"]))
    n = meta["count"]
    # the loose particles' state in particle order, from the device arrays in storage order
    slot_of = slots_of(data["device/order.ids"]) if meta["permuted"] else np.arange(n)
    state = {key: data[f"device/a.{k}"][:n][slot_of].astype(np.float64)
             for key, k in (("position", "x"), ("velocity", "v"), ("angular_velocity", "w"), ("orientation", "q"))}
    scene = dataclasses.replace(
        scene, **state, radius=p["radius"], mass=p["mass"],
        particle_material=p["material"].astype(np.int32) if "material" in p else None)
    bodies = scene.bodies.count if scene.bodies is not None else 0
    if bodies != meta["bodies"]:
        raise SnapshotError(f"{path}: its scene makes {bodies} bodies, the saved world had {meta['bodies']}")
    if bodies:
        b = {k.split("/", 1)[1]: v.astype(np.float64) for k, v in data.items() if k.startswith("bodies/")}
        scene = dataclasses.replace(scene, bodies=dataclasses.replace(
            scene.bodies, position=b["position"], orientation=b["orientation"], velocity=b["velocity"],
            angular_velocity=b["angular_velocity"]))
    return scene


# What a world started from a saved bed (world.initial_state) takes from the file: the particles'
# and bodies' state, not the colliders' or the settings (the scene gives those)
_BED_SKIPS = ("colliders.",)
# ... and what a bed scene may hold in another shape: the rolling springs (rolling friction turned
# on or off: they start at zero, or are dropped) and the material index (a pair the bed had not)
_BED_MAY_RESHAPE = ("history.roll", "history.pair_roll", "material")
# ... and what a file from before the list's fitted table lacks: the table keeps the fit the world
# was made with (to the saved particles); from before the list held its contacts' histories: they
# are all keyed there, and the list's rebuild on loading moves the listed ones to their entries
_MAY_BE_MISSING = ("list.dims", "list.count", "list.items", "history.pair_spring", "history.pair_roll",
                   "history.pair_held")
# ... and what such a file holds as one sum a collider: the wrench sums, now in lanes
_LANED = ("colliders.impulse", "colliders.moment")
# The file holds these [particle, entry]; the device keeps them [entry, particle] (verlet.py)
_TRANSPOSED = ("list.items",)


def _into_first_lane(sums: np.ndarray, shape: tuple) -> np.ndarray:
    """One sum a collider (a file from before the lanes) as the same sums in lane 0."""
    out = np.zeros(shape, dtype=sums.dtype)
    out[:, 0] = sums
    return out


def apply(world, data: dict, path: str | Path, whole: bool = True):
    """Put the saved state into ``world`` (built from ``scene_of`` the same data); ``whole``
    False: only the particles and bodies (a bed: ``bed_scene``), with time, steps and the
    settings the world's own, and the contacts with colliders forgotten where the scene's
    colliders are not the saved ones."""
    meta = json.loads(str(data["meta"]))
    colliders = meta["colliders"] if whole else world.colliders.count
    if (meta["count"], meta["n_all"], colliders) != (world.count, world.model.n_all, world.colliders.count):
        raise SnapshotError(f"{path}: the saved world has {meta['count']} particles, {meta['n_all']} in all "
                            f"and {meta['colliders']} colliders; its scene made {world.count}, "
                            f"{world.model.n_all} and {world.colliders.count}")
    if meta["precision"] != world.precision:
        raise SnapshotError(f"{path}: saved in {meta['precision']}, loading in {world.precision}")
    if whole:
        world.configure(dt=meta["dt"], restitution=meta["restitution"], friction=meta["friction"],
                        gravity=meta["gravity"])
    solver, st = world.solver, world.stepper
    for name, array in _device_arrays(world).items():
        if not whole and name.startswith(_BED_SKIPS):
            continue
        saved = data.get(f"device/{name}")
        if saved is None and name in _MAY_BE_MISSING:
            if name != "list.dims":  # (nothing held at list entries: the rebuild finds them keyed)
                array.zero_()
            continue
        if name == "list.dims" and saved is not None and not solver.neighbours.grid.accepts(saved):
            raise SnapshotError(f"{path}: device/list.dims {np.asarray(saved).tolist()} does not split "
                                f"the list's table of 2^{solver.neighbours.grid.bits} buckets")
        want = tuple(array.shape) + tuple(getattr(array.dtype, "_shape_", ()))
        if name in _TRANSPOSED:  # (2-D int arrays) the file's layout
            want = want[::-1]
        if name in _LANED and saved is not None and saved.shape == (want[0], 3):
            saved = _into_first_lane(saved, want)
        if not whole and name in _BED_MAY_RESHAPE and saved is not None and saved.shape != want:
            continue  # rolling resistance turned on or off, a table the bed had not: start afresh
        if saved is None or saved.shape != want:
            raise SnapshotError(f"{path}: device/{name} is missing or has another shape "
                                f"({None if saved is None else saved.shape} for {want})")
        array.assign(np.ascontiguousarray(saved.T) if name in _TRANSPOSED else saved)
    world.model.constants.rows_written()
    world.colliders.forget_sums()
    if not whole:
        _forget_colliders(world, data)
    solver.history.held_from_keys()  # (derived from the keys: not saved)
    if solver.cell_order is not None:
        solver.cell_order.restore(meta["permuted"])
    if solver.neighbours is not None:  # the list and its grid as they were built
        solver.neighbours.rebuild_as_built(world.model.constants.radius, solver.body_args)
    st.restore_host_state(meta["stepper"], substeps=whole)
    if not whole:  # a new run from the bed: its own time, steps and colliders
        st.a.clock.zero_()
        st.b.clock.zero_()
        return
    if solver.keep_colliders_out_of_line(meta.get("colliders_out_of_line")):
        st.forget_graphs()
    world.colliders.restore_host_state({
        **{name: data[f"colliders/{name}"] for name in ("x", "q", "v", "w", "taken", "last_wrench")},
        "set": meta["collider_set"], "taken_time": meta["collider_taken_time"]})
    world.time, world.steps = float(meta["time"]), int(meta["steps"])


def _forget_colliders(world, data: dict):
    """A bed under other colliders than it was saved with: its contacts with the saved colliders
    (history keys below the planes') are not these colliders' contacts."""
    saved = json.loads(str(data["scene/raw"]))
    raw = world.scene.raw
    if [saved.get("colliders"), saved.get("control_sphere")] == [raw.get("colliders"), raw.get("control_sphere")]:
        return
    key = world.solver.history.key
    k = key.numpy()
    k[k <= -2 - world.model.num_planes] = -1
    key.assign(k)


# The material keys it may change: what sets damping and sliding, not the overlaps the bed rests on
BED_MATERIAL_KEYS_FREE = ("restitution", "friction", "rolling_friction")


def bed_scene(scene):
    """(the Scene with its particles and bodies from world.initial_state, the file's entries):
    SceneError naming the key where the scene and the saved world disagree on what the bed's
    overlaps depend on (the precision, the solver, the materials' stiffness and density, the
    planes)."""
    path = scene.initial_state
    with refusals(path, bed=True):
        data = read(path)
        saved = scene_of(data, path)
    for key in ("precision", "solver", "neighbours"):
        if getattr(scene, key) != getattr(saved, key):
            raise SceneError(f"world.{key}: {getattr(scene, key)}, but the saved world "
                             f"(world.initial_state) ran {getattr(saved, key)}")
    names = [m.name for m in scene.materials]
    # a body's inline friction made a material of its own, after the named ones: it comes with the bed
    saved_names = [m.name for m in saved.materials if is_material_name(m.name)]
    if names != saved_names:
        raise SceneError(f"materials: {', '.join(names) or 'none'}, but the saved world "
                         f"(world.initial_state) has {', '.join(saved_names) or 'none'} (in this order)")
    scene = dataclasses.replace(scene, materials=scene.materials + saved.materials[len(names):])
    for i in range(1 + len(scene.materials)):
        mine, theirs = scene.material(i), saved.material(i)
        where = "material" if i == 0 else f"materials.{mine.name}"
        for field in dataclasses.fields(mine):
            if field.name in BED_MATERIAL_KEYS_FREE + ("name",):
                continue
            a, b = getattr(mine, field.name), getattr(theirs, field.name)
            if a != b:
                key = "model" if field.name == "model" else field.name
                raise SceneError(f"{where}.{key}: {a:g} differs from the saved world's {b:g} "
                                 f"(world.initial_state): the bed settled on it" if isinstance(a, float) else
                                 f"{where}.{key}: {a} differs from the saved world's {b} (world.initial_state)")
    if not np.array_equal(scene.planes, saved.planes):
        raise SceneError("planes: differ from the saved world's (world.initial_state): the bed rests on them")
    bodies = saved.bodies.count if saved.bodies is not None else 0
    for i, sensor in enumerate(scene.sensors):
        if isinstance(sensor.attach_to, int) and sensor.attach_to >= bodies:
            raise SceneError(f"sensors[{i}].attach_to.body: {sensor.attach_to}, but the saved world "
                             f"(world.initial_state) has {bodies} bodies")
    # the scene's own mapping with the bed's bodies in it, so a world saved later needs no bed file
    raw = dict(scene.raw, world={k: v for k, v in scene.raw["world"].items() if k != "initial_state"},
               particles=[])
    if "bodies" in saved.raw:
        raw["bodies"] = saved.raw["bodies"]
    bed = dataclasses.replace(scene, position=saved.position, velocity=saved.velocity,
                              angular_velocity=saved.angular_velocity, orientation=saved.orientation,
                              radius=saved.radius, mass=saved.mass, particle_material=saved.particle_material,
                              bodies=saved.bodies, raw=raw)
    return bed, data


def saved_device(data: dict) -> str:
    """The device the world was saved on where this machine has it, else the CPU."""
    device = json.loads(str(data["meta"]))["device"]
    return "cpu" if device.startswith("cuda") and wp.get_cuda_device_count() == 0 else device

