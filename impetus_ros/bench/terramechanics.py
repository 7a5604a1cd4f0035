"""Terramechanics on a settled sand bed: a plate pressed in at constant speed (pressure against
sinkage, Bekker's law fitted) and a rigid wheel driven at fixed slips (drawbar pull, driving
torque and sinkage against slip), with the real-time factor of each run.

    python -m impetus_ros.bench.terramechanics [--quick] [--device cpu|cuda] [--only plate|wheel]
                                               [--scale S] [--beds DIR] [--out DIR]

The scenes are config/plate_sinkage.yaml and config/wheel_on_sand.yaml; both start from the bed
config/sand_bed.yaml settles into (config/beds/sand_bed.npz, shipped: 3,132 grains of 3.6 and 4.4
mm radius, Hertz-Mindlin E 1e7 Pa, nu 0.3, e 0.5, mu 0.5, mu_r 0.05, 2600 kg/m^3, in a 30 x 12 cm
box ~4.8 cm deep whose floor and walls are static box colliders). ``--scale S`` < 1 makes the same
box of grains S times smaller (1/S^3 as many, dt S times shorter), settles it once (a log line
says so; it is saved under --beds and used again) and runs the same plates and wheel on it: the
GPU sizes, 0.25 (~200k grains) to 0.15 (~930k).

Plate (Bekker 1969, "Introduction to terrain-vehicle systems"; Wong, "Theory of ground vehicles"):
each plate starts 1 mm above the highest grain under it and comes down at APPROACH_SPEED to 4 mm
above the bed's surface there (the mean, over 1 cm cells of its footprint, of the highest grain
top in each), then on at PLATE_SPEED; the grains' vertical
force on it (World.collider_wrench, averaged over each sample interval) over its area is the
pressure p, and the sinkage z is the surface height minus the plate's underside. p = k z^n is
fitted in log-log space for z >= FIT_FROM; with two widths b (plate_narrow 4 cm, plate_wide 8 cm,
both 9 cm long, across the bed) one n for both and k = k_c / b + k_phi for each separate k_c and
k_phi (one width alone gives only their sum at that b).

Wheel (Wong; Ding et al. 2011 for slip tests of rigid wheels): a kinematic cylinder of radius 5 cm
and width 4 cm carrying WHEEL_LOAD. Its height is free: the benchmark integrates M z'' = F_z - W
(M = W / g) from the measured wrench every CONTROL_STEPS steps, so the wheel sinks until the bed
carries it. It first sinks in without moving (SINK_TIME), then is driven at forward speed
WHEEL_SPEED with the spin w = v / ((1 - s) r) that makes the slip s = 1 - v / (w r). Over the
second half of its travel: drawbar pull DP = the grains' force on it along the travel, driving
torque T = minus the grains' torque about its axis (the motor's torque at steady spin), sinkage =
the bed's surface under the wheel before it came, minus the wheel's lowest point.

The real-time factor of each run is its simulated time over its wall time, measurement reads
included (they are what a controller in the loop would also pay).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config"
BED_SCENE = CONFIG / "sand_bed.yaml"
BED_FILE = CONFIG / "beds" / "sand_bed.npz"
PLATE_SCENE = CONFIG / "plate_sinkage.yaml"
WHEEL_SCENE = CONFIG / "wheel_on_sand.yaml"
RESULTS = Path(__file__).resolve().parent / "results"

G = 9.81
PLATES = ("plate_narrow", "plate_wide")
PLATE_SPEED = 0.02  # m/s, down
PLATE_GAP = 0.001  # m: the plate starts this far above the highest grain under it
APPROACH_SPEED = 0.1  # m/s down ...
APPROACH_TO = 0.004  # m: ... until its underside is this far above the surface (then PLATE_SPEED)
PLATE_DEPTH = 0.015  # m of sinkage
FIT_FROM = 0.002  # m: Bekker's fit starts at this sinkage (a quarter of a grain)
SAMPLE_TIME = 0.0025  # s between wrench reads (the plate; the wheel's control period is below)
WHEEL = "wheel"
WHEEL_LOAD = 4.0  # N (the bed weighs ~6 N: a heavier wheel reaches the floor)
WHEEL_SPEED = 0.1  # m/s forward
SLIPS = (0.1, 0.3, 0.5, 0.7)
SINK_TIME = 0.15  # s of sinking in before the drive
WHEEL_TRAVEL = 0.08  # m driven
CONTROL_STEPS = 10  # steps between the wheel's wrench reads and height updates
SETTLE_TIME = 1.0  # s a generated (--scale) bed settles
SURFACE_CELL = 0.01  # m: the surface is the mean of the highest grain top in cells this wide


# ---- the scenes -------------------------------------------------------------------------------

def read_scene(path: Path) -> dict:
    """A scene file as its mapping (the project's YAML reader: YAML 1.2 numbers)."""
    from impetus_ros.physics.scene.file import load_yaml, read_text
    return load_yaml(read_text(Path(path)))


def bed_particles(scale: float = 1.0) -> list:
    """sand_bed.yaml's two interleaved jittered lattices with every length S times smaller."""
    items = read_scene(BED_SCENE)["particles"]
    out = []
    for item in items:
        b = dict(item["block"])
        lower = np.asarray(items[0]["block"]["lower"], dtype=float)
        offset = np.asarray(b["lower"], dtype=float) - lower  # the second lattice's half spacing
        b.update(radius=b["radius"] * scale, spacing=b["spacing"] * scale,
                 lower=(lower + offset * scale).tolist())
        out.append({"block": b})
    return out


def scaled(raw: dict, scale: float, bed_file: Path | None, length: int = 1) -> dict:
    """A scene's mapping for grains S times smaller: dt S times shorter, the bed from ``bed_file``
    (None: the mapping's own particles, scaled); ``length`` > 1: the box that many times as long
    along x (lengthened)."""
    raw = json.loads(json.dumps(raw))
    world = raw.setdefault("world", {})
    world["dt"] = float(world["dt"]) * scale
    if bed_file is not None:
        world["initial_state"] = str(Path(bed_file).absolute())
        raw.pop("particles", None)
    else:
        world.pop("initial_state", None)
        raw["particles"] = bed_particles(scale)
    return lengthened(raw, length)


def lengthened(raw: dict, length: int) -> dict:
    """The box ``length`` times as long along x, the same cross-section: the x_max wall moved out,
    the floor and the y walls stretched with it, the particle blocks (if any) filling the longer
    box with the same lattices. The x_min wall and everything near it stay where they were."""
    if length == 1:
        return raw
    if int(length) != length or length < 1:
        raise ValueError(f"length must be a whole number >= 1, got {length}")
    raw = json.loads(json.dumps(raw))
    (x_lo, x_hi), _, _ = box_inside(raw)
    extra = (x_hi - x_lo) * (length - 1)
    for name in ("floor", "wall_x_max", "wall_y_min", "wall_y_max"):
        _, item = collider_entry(raw, name, "box", mode="static")
        position = [float(c) for c in item["position"]]
        if name == "wall_x_max":
            position[0] += extra
        else:
            size = [float(c) for c in item["shape"]["box"]["size"]]
            size[0] += extra
            position[0] += extra / 2
            item["shape"]["box"]["size"] = size
        item["position"] = position
    for item in raw.get("particles") or []:
        block = item["block"]
        block["upper"] = [float(block["upper"][0]) + extra] + [float(c) for c in block["upper"][1:]]
    return raw


def tool(world, name: str, kind: str):
    """The kinematic collider ``name`` of ``kind`` (box, cylinder) a measurement drives, or a
    SceneError naming the scene key that is wrong."""
    from impetus_ros.physics.scene import SceneError
    names = world.collider_names
    if name not in names:
        raise SceneError(f"colliders: the scene has no collider named {name!r} (it has: {', '.join(names)})")
    i = names.index(name)
    spec = world.collider_specs[i]
    if spec.kind != kind:
        raise SceneError(f"colliders[{i}].shape: {name} must be a {kind}, got {spec.kind}")
    if spec.mode != "kinematic":
        raise SceneError(f"colliders[{i}].mode: {name} must be kinematic (the benchmark moves it), got {spec.mode}")
    return spec


def collider_entry(raw: dict, name: str, kind: str, mode: str = "kinematic") -> tuple[int, dict]:
    """(index, mapping) of the collider ``name`` of shape ``kind`` in a scene's mapping (a peer code
    builds the same tool from it), or a SceneError naming the key that is wrong."""
    from impetus_ros.physics.scene import SceneError
    items = raw.get("colliders") or []
    for i, item in enumerate(items):
        if isinstance(item, dict) and item.get("name") == name:
            shape = item.get("shape") or {}
            if kind not in shape:
                raise SceneError(f"colliders[{i}].shape: {name} must be a {kind}, got {', '.join(shape) or 'none'}")
            if item.get("mode", "static") != mode:
                raise SceneError(f"colliders[{i}].mode: {name} must be {mode}, got {item.get('mode', 'static')}")
            return i, item
    names = [c.get("name") for c in items if isinstance(c, dict)]
    raise SceneError(f"colliders: the scene has no collider named {name!r} (it has: {', '.join(map(str, names))})")


def box_inside(raw: dict) -> tuple[tuple[float, float], ...]:
    """The box the bed fills, from its floor and four walls (static box colliders): the x, y
    spans between the walls' inner faces and z from the floor's top (a SceneError names a
    missing or misplaced one)."""
    from impetus_ros.physics.scene import SceneError
    faces = {}
    for name, axis, side in (("floor", 2, +1), ("wall_x_min", 0, +1), ("wall_x_max", 0, -1),
                             ("wall_y_min", 1, +1), ("wall_y_max", 1, -1)):
        i, item = collider_entry(raw, name, "box", mode="static")
        size = item["shape"]["box"]["size"]
        faces[name] = float(item["position"][axis]) + side * float(size[axis]) / 2
    spans = ((faces["wall_x_min"], faces["wall_x_max"]), (faces["wall_y_min"], faces["wall_y_max"]))
    for axis, (lo, hi) in zip("xy", spans):
        if not lo < hi:
            raise SceneError(f"colliders: the walls along {axis} leave no room between them ({lo:g} to {hi:g})")
    return spans[0], spans[1], (faces["floor"], faces["floor"] + 1.0)


def wheel_room(length: int = 1) -> float:
    """m the wheel of the wheel scene can drive in the trench ``length`` times as long: its front
    stays a radius short of the x_max wall (the bed ahead of it is what it measures)."""
    raw = read_scene(WHEEL_SCENE)
    (_, x_hi), _, _ = box_inside(lengthened(raw, length))
    _, wheel = collider_entry(raw, WHEEL, "cylinder")
    return x_hi - float(wheel["position"][0]) - 2 * float(wheel["shape"]["cylinder"]["radius"])


def control_steps_for(dt: float, scale: float = 1.0) -> int:
    """Steps of ``dt`` in the wheel's control period (CONTROL_STEPS of the scene's own dt)."""
    scene_dt = float(read_scene(WHEEL_SCENE)["world"]["dt"]) * scale
    return max(1, math.floor(CONTROL_STEPS * scene_dt / dt + 0.5))


def shape_size(world, name: str, kind: str) -> dict:
    """The tool's dimensions as the scene gives them: box {size}, cylinder {radius, length}."""
    i = world.collider_names.index(name)
    tool(world, name, kind)
    return world.scene.raw["colliders"][i]["shape"][kind]


def surface_of(positions, radii, x_range, y_range, cell: float = SURFACE_CELL) -> float:
    """The surface of grains (positions, radii) over a rectangle: the mean over ``cell``-wide
    squares of the highest grain top (z + r) in each (squares without a grain are left out)."""
    p, r = np.asarray(positions, dtype=float), np.asarray(radii, dtype=float)
    inside = ((p[:, 0] >= x_range[0]) & (p[:, 0] <= x_range[1])
              & (p[:, 1] >= y_range[0]) & (p[:, 1] <= y_range[1]))
    if not inside.any():
        raise ValueError(f"no grain under x {x_range}, y {y_range}")
    ix = np.floor((p[inside, 0] - x_range[0]) / cell).astype(int)
    iy = np.floor((p[inside, 1] - y_range[0]) / cell).astype(int)
    top = p[inside, 2] + r[inside]
    best: dict = {}
    for key, z in zip(zip(ix.tolist(), iy.tolist()), top.tolist()):
        best[key] = max(best.get(key, -np.inf), z)
    return float(np.mean(list(best.values())))


def highest_top(positions, radii, x_range, y_range) -> float:
    """The highest grain top (z + r) over a rectangle."""
    p, r = np.asarray(positions, dtype=float), np.asarray(radii, dtype=float)
    inside = ((p[:, 0] >= x_range[0]) & (p[:, 0] <= x_range[1])
              & (p[:, 1] >= y_range[0]) & (p[:, 1] <= y_range[1]))
    return float(np.max(p[inside, 2] + r[inside]))


def surface_height(world, x_range, y_range, cell: float = SURFACE_CELL) -> float:
    """surface_of the world's grains now."""
    s = world.state()
    return surface_of(s["position"], s["radius"], x_range, y_range, cell)


def track_surface(positions, radii, x_from: float, x_to: float, y_range, cell: float = SURFACE_CELL):
    """The surface along a strip, as a function of x (linear between cell centres)."""
    cells = np.arange(x_from, x_to + 1e-9, cell)
    zs = np.array([surface_of(positions, radii, (xc, xc + cell), y_range, cell) for xc in cells])
    centres = cells + cell / 2
    return lambda x: float(np.interp(x, centres, zs))


def bed_grains(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), radii (N,)) of a saved bed's loose grains, read with numpy alone (for a
    peer code that starts from the same grains); in the file's storage order, both alike."""
    with np.load(Path(path), allow_pickle=False) as data:
        count = int(json.loads(str(data["meta"]))["count"])
        return (np.asarray(data["device/a.x"][:count], dtype=np.float64),
                np.asarray(data["device/radius"][:count], dtype=np.float64))


def park(world, keep: str):
    """Every kinematic collider but ``keep`` stays where the scene put it (well above the bed)."""
    for i, name in enumerate(world.collider_names):
        if name != keep and world.colliders.kinematic[i]:
            world.stop_collider(name)


class Timed:
    """A run's real-time factor: its simulated seconds (sim_time) over its wall seconds (wall_time)."""

    @property
    def rtf(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("nan")


# ---- the plate ----------------------------------------------------------------------------------

@dataclass
class PlateRun(Timed):
    name: str
    width: float  # b, m (the smaller side)
    length: float
    surface: float  # m
    sinkage: list = field(default_factory=list)  # m
    pressure: list = field(default_factory=list)  # Pa
    force_before_contact: float = 0.0  # N: the largest |F_z| while the plate was above every grain
    sim_time: float = 0.0
    wall_time: float = 0.0


def press_plate(world, name: str, speed: float = PLATE_SPEED, depth: float = PLATE_DEPTH,
                sample_time: float = SAMPLE_TIME, approach_speed: float = APPROACH_SPEED,
                approach_to: float = APPROACH_TO) -> PlateRun:
    """Press plate ``name`` (a kinematic box; b its smaller horizontal side) into the bed from
    PLATE_GAP above the highest grain under it: at ``approach_speed`` to ``approach_to`` above
    the surface, then at ``speed`` to ``depth`` of sinkage; p and z every sample, both phases."""
    size = shape_size(world, name, "box")["size"]
    sx, sy, thick = (float(v) for v in size)
    b, length = min(sx, sy), max(sx, sy)
    x0, y0, _ = world.collider_pose(name)[0]
    park(world, name)
    surface = surface_height(world, (x0 - sx / 2, x0 + sx / 2), (y0 - sy / 2, y0 + sy / 2))
    s = world.state()
    top_grain = highest_top(s["position"], s["radius"], (x0 - sx / 2, x0 + sx / 2), (y0 - sy / 2, y0 + sy / 2))
    bottom0 = max(surface, top_grain) + PLATE_GAP  # above every grain: the first contact is a slow one
    k = max(1, round(sample_time / world.dt))
    run = PlateRun(name, b, length, surface)

    def sample(v: float):
        world.step(k)
        force, _ = world.collider_wrench(name)
        bottom = world.collider_pose(name)[0][2] - thick / 2
        mid = bottom + 0.5 * v * k * world.dt  # the average over the interval belongs to its middle
        if mid > top_grain:
            run.force_before_contact = max(run.force_before_contact, abs(float(force[2])))
        run.sinkage.append(surface - mid)
        run.pressure.append(float(force[2]) / (b * length))
        return bottom

    t0, sim0 = time.perf_counter(), world.time
    world.set_collider_pose(name, [x0, y0, bottom0 + thick / 2], velocity=[0.0, 0.0, -approach_speed],
                            angular_velocity=[0.0, 0.0, 0.0])
    world.collider_wrench(name)  # the samples' averages start here
    for _ in range(max(0, math.floor((bottom0 - surface - approach_to) / (approach_speed * world.dt * k)))):
        sample(approach_speed)
    p = world.collider_pose(name)[0]
    world.set_collider_pose(name, p, velocity=[0.0, 0.0, -speed], angular_velocity=[0.0, 0.0, 0.0])
    while surface - sample(speed) < depth:
        pass
    run.wall_time, run.sim_time = time.perf_counter() - t0, world.time - sim0
    return run


def r_squared(resid: np.ndarray, y: np.ndarray) -> float:
    """1 - SS_res / SS_tot (NaN where y does not vary: nothing to explain)."""
    total = float(((y - y.mean()) ** 2).sum())
    return 1.0 - float(resid @ resid) / total if total > 0 else float("nan")


def fit_power(z, p, z_from: float = FIT_FROM) -> tuple[float, float, float]:
    """(n, k, r2) of p = k z^n by least squares in log-log space over z >= z_from, p > 0."""
    z, p = np.asarray(z, dtype=float), np.asarray(p, dtype=float)
    keep = (z >= z_from) & (p > 0)
    if keep.sum() < 3:
        raise ValueError(f"fewer than 3 samples with sinkage >= {z_from} m and pressure > 0")
    lz, lp = np.log(z[keep]), np.log(p[keep])
    n, lk = np.polyfit(lz, lp, 1)
    resid = lp - (n * lz + lk)
    r2 = r_squared(resid, lp)
    return float(n), float(math.exp(lk)), r2


def fit_bekker(runs: list[PlateRun], z_from: float = FIT_FROM) -> dict:
    """One n for every width, k = k_c / b + k_phi from the widths' intercepts (least squares in
    log-log space with a common slope); with one width only k (k_c and k_phi are None)."""
    cols, rows, ys = [], [], []
    for j, run in enumerate(runs):
        z, p = np.asarray(run.sinkage), np.asarray(run.pressure)
        keep = (z >= z_from) & (p > 0)
        for lz, lp in zip(np.log(z[keep]), np.log(p[keep])):
            row = np.zeros(1 + len(runs))
            row[0], row[1 + j] = lz, 1.0
            rows.append(row)
            ys.append(lp)
        cols.append(run.width)
    a, y = np.array(rows), np.array(ys)
    sol, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ sol
    r2 = r_squared(resid, y)
    n, ks = float(sol[0]), [float(math.exp(v)) for v in sol[1:]]
    out = {"n": n, "k": dict(zip([r.name for r in runs], ks)), "r2": r2, "k_c": None, "k_phi": None}
    if len(runs) >= 2:  # k = k_c (1/b) + k_phi: a line through (1/b, k)
        inv_b = np.array([1.0 / b for b in cols])
        k_c, k_phi = np.polyfit(inv_b, np.array(ks), 1)
        out.update(k_c=float(k_c), k_phi=float(k_phi))
    return out


# ---- the wheel ----------------------------------------------------------------------------------

@dataclass
class WheelRun(Timed):
    slip: float
    speed: float  # v, m/s
    spin: float  # w, rad/s
    load: float  # N
    drawbar_pull: float = 0.0  # N, mean over the second half of the travel
    torque: float = 0.0  # N m
    sinkage: float = 0.0  # m
    sinkage_static: float = 0.0  # m, after sinking in, before the drive
    vertical_force: float = 0.0  # N, mean F_z (carries the load once steady)
    sim_time: float = 0.0
    wall_time: float = 0.0
    trace: list = field(default_factory=list)  # (x, DP, T, sinkage) per control period


def drive_wheel(world, slip: float, speed: float = WHEEL_SPEED, load: float = WHEEL_LOAD,
                travel: float = WHEEL_TRAVEL, sink_time: float = SINK_TIME,
                control_steps: int = CONTROL_STEPS, ahead: bool = False) -> WheelRun:
    """Sink the wheel in under ``load``, then drive it ``travel`` at ``speed`` and the spin that
    makes ``slip``; its height follows M z'' = F_z - W from the measured wrench. ``ahead``: each
    control period is launched before the previous one's wrench is read (World.step with
    wait=False), so the host's work overlaps the device's and the height acts on a wrench one
    period older, as a controller on a ROS graph would."""
    if not 0.0 <= slip < 1.0:
        raise ValueError(f"slip must be in [0, 1), got {slip}")
    dims = shape_size(world, WHEEL, "cylinder")
    radius, width = float(dims["radius"]), float(dims["length"])
    (x0, y0, _), q = world.collider_pose(WHEEL)
    park(world, WHEEL)
    # the surface along the wheel's whole track, before it comes (a strip as wide as the wheel)
    s = world.state()
    surface_at = track_surface(s["position"], s["radius"], x0 - radius, x0 + travel + radius,
                               (y0 - width / 2, y0 + width / 2))
    mass = load / G
    z = surface_at(x0) + radius + 0.0005
    vz, spin = 0.0, speed / ((1.0 - slip) * radius)
    h = control_steps * world.dt
    run = WheelRun(slip, speed, spin, load)
    last = None  # ahead: the period launched before, not read yet: (call, x, z at its end)

    def period(v: float, w: float):
        """One control period launched; returns the read period's x, z, force and torque (None
        for the first period ahead: nothing was launched before it)."""
        nonlocal z, vz, last
        p = world.collider_pose(WHEEL)[0]
        world.set_collider_pose(WHEEL, [p[0], y0, z], q if v == 0 else None, velocity=[v, 0.0, vz],
                                angular_velocity=[0.0, w, 0.0])
        call = world.step(control_steps, wait=not ahead)
        end = world.collider_pose(WHEEL)[0]  # dead reckoned through the launched period
        z = float(end[2])
        launched = (call, float(end[0]), z)
        read, last = (last, launched) if ahead else (launched, None)
        if read is None:
            return None
        force, torque = read[0].collider_wrench(WHEEL)
        vz += (float(force[2]) - load) / mass * h
        return read[1], read[2], force, torque

    world.set_collider_pose(WHEEL, [x0, y0, z], q, velocity=[0.0, 0.0, 0.0], angular_velocity=[0.0, 0.0, 0.0])
    world.collider_wrench(WHEEL)
    t0, sim0 = time.perf_counter(), world.time
    z_read = z
    for _ in range(max(1, round(sink_time / h))):
        got = period(0.0, 0.0)
        z_read = got[1] if got is not None else z_read
    run.sinkage_static = surface_at(x0) - (z_read - radius)
    samples = []
    while world.collider_pose(WHEEL)[0][0] < x0 + travel:
        got = period(speed, spin)
        if got is None:
            continue
        x, z_read, force, torque = got
        sink = surface_at(x) - (z_read - radius)
        run.trace.append((float(x), float(force[0]), float(-torque[1]), sink))
        if x >= x0 + travel / 2:
            samples.append((float(force[0]), float(-torque[1]), sink, float(force[2])))
    world.settle()
    run.wall_time, run.sim_time = time.perf_counter() - t0, world.time - sim0
    world.stop_collider(WHEEL)
    dp, tq, sk, fz = np.mean(np.array(samples), axis=0)
    run.drawbar_pull, run.torque, run.sinkage, run.vertical_force = float(dp), float(tq), float(sk), float(fz)
    return run


# ---- the bed and the world ----------------------------------------------------------------------

def bed_for(scale: float, beds: Path, device: str, log=print, length: int = 1) -> Path:
    """The saved bed for ``scale`` and ``length``: the shipped one at 1 and 1, else settled once
    and kept in ``beds``."""
    if scale == 1.0 and length == 1:
        return BED_FILE
    from impetus_ros.physics import World
    path = Path(beds) / (f"sand_bed_scale{scale:g}" + (f"_length{length}" if length != 1 else "") + ".npz")
    if path.exists():
        log(f"bed: {path} (settled earlier)")
        return path
    scene = scaled(read_scene(BED_SCENE), scale, None, length)
    world = World.from_scene(_loaded(scene, BED_SCENE.parent), device=device)
    log(f"bed: generating {world.count:,} grains at scale {scale:g}, {length} x as long "
        f"(dt {world.dt:.3g} s), settling "
        f"{SETTLE_TIME:g} s simulated on {device} ...")
    t0 = time.perf_counter()
    world.step(max(1, round(SETTLE_TIME / world.dt)))
    path.parent.mkdir(parents=True, exist_ok=True)
    world.save_state(path)
    log(f"bed: settled in {time.perf_counter() - t0:.1f} s wall, kinetic energy "
        f"{world.stats()['kinetic_energy'] / world.count:.3g} J a grain; saved {path}")
    return path


def _loaded(raw: dict, base_dir: Path):
    from impetus_ros.physics.scene import load_scene
    return load_scene(raw, base_dir=base_dir)


def make_world(scene_path: Path, scale: float, bed: Path, device: str, length: int = 1,
               dt: float | None = None, substeps: int | None = None):
    """The plate or wheel scene from ``bed`` (the file's own at scale 1), in a box ``length``
    times as long; ``dt`` and ``substeps``: instead of the scene's (scaled) ones."""
    from impetus_ros.physics import World
    if scale == 1.0 and length == 1 and dt is None and substeps is None \
            and Path(bed).resolve() == BED_FILE.resolve():
        return World.from_scene(scene_path, device=device)
    raw = scaled(read_scene(scene_path), scale, bed, length)
    if dt is not None:
        raw["world"]["dt"] = float(dt)
    if substeps is not None:
        raw["world"]["substeps"] = int(substeps)
    return World.from_scene(_loaded(raw, scene_path.parent), device=device)


# ---- the report ---------------------------------------------------------------------------------

def plate_table(runs: list[PlateRun], rows: int = 8) -> list[str]:
    out = ["| sinkage z (mm) | " + " | ".join(f"p {r.name} b={r.width * 100:g} cm (kPa)" for r in runs) + " |",
           "|---:|" + "---:|" * len(runs)]
    top = min(max(r.sinkage) for r in runs)
    for zq in np.linspace(top / rows, top, rows):
        cells = [f"{np.interp(zq, r.sinkage, r.pressure) / 1e3:.3g}" for r in runs]
        out.append(f"| {zq * 1e3:.2f} | " + " | ".join(cells) + " |")
    return out


def report(device: str, command: str, scale: float, grains: int, dt: float, substeps: int,
           plates: list[PlateRun] | None, bekker: dict | None, wheels: list[WheelRun] | None,
           speed: float = PLATE_SPEED, length: int = 1) -> str:
    from .validation.sweep import header
    bed = read_scene(BED_SCENE)
    m = bed["material"]
    radii = " and ".join(f"{float(p['block']['radius']) * scale * 1e3:g}" for p in bed["particles"])
    d = 2 * scale * float(np.mean([float(p["block"]["radius"]) for p in bed["particles"]]))  # mean diameter
    floor = box_inside(bed)[2][0]
    lines = [header(device, command), "",
             f"Bed: {grains:,} grains (scale {scale:g}: radii {radii} mm"
             + (f"; the box {length} times as long along x" if length != 1 else "") + f"), {m['model']} "
             f"E {float(m['youngs_modulus']):g} Pa, nu {m['poisson_ratio']:g}, e {m['restitution']:g}, "
             f"mu {m['friction']:g}, "
             f"mu_r {m.get('rolling_friction', 0):g}, {float(m['density']):g} kg/m^3, dt {dt:.3g} s "
             f"({substeps} substep{'s' if substeps != 1 else ''}), float32; scenes "
             "config/plate_sinkage.yaml and config/wheel_on_sand.yaml from the settled bed.", ""]
    if plates:
        cohesionless = ("; k_c < 0: the wider plate bears more at the same sinkage, as a cohesionless soil does"
                        if bekker and bekker["k_c"] is not None and bekker["k_c"] < 0 else "")
        lines += ["## Plate sinkage", "",
                  f"Plates {plates[0].length * 100:g} cm long pressed at {speed * 1e3:g} mm/s; p = F_z / (b l).", ""]
        lines += plate_table(plates) + [""]
        lines += ["| plate | b (cm) | n (own fit) | k (own fit) | R² (log-log) | max |F_z| before contact (N) | RTF |",
                  "|---|---:|---:|---:|---:|---:|---:|"]
        for r in plates:
            n, k, r2 = fit_power(r.sinkage, r.pressure)
            lines.append(f"| {r.name} | {r.width * 100:g} | {n:.3f} | {k:.4g} | {r2:.4f} | "
                         f"{r.force_before_contact:.3g} | {r.rtf:.3g} |")
        lines += ["", f"Bekker, one n for both widths (z >= {FIT_FROM * 1e3:g} mm): **n = {bekker['n']:.3f}**, "
                  f"k_c = {bekker['k_c']:.4g} N/m^(n+1), k_phi = {bekker['k_phi']:.4g} N/m^(n+2) "
                  f"(R² {bekker['r2']:.4f}{cohesionless}). The plates are "
                  f"{' and '.join(f'{r.width / d:.0f}' for r in plates)} grain diameters wide and the floor is "
                  f"~{(plates[0].surface - floor) / d:.0f} diameters below the surface: these are this box's "
                  "figures, not a semi-infinite soil's."
                  if bekker and bekker["k_c"] is not None else "", ""]
    if wheels:
        w0 = wheels[0]
        _, item = collider_entry(read_scene(WHEEL_SCENE), WHEEL, "cylinder")
        cyl = item["shape"]["cylinder"]
        lines += ["## Wheel at fixed slip", "",
                  f"Rigid wheel r {float(cyl['radius']) * 100:g} cm, width {float(cyl['length']) * 100:g} cm, "
                  f"load {w0.load:g} N, v {w0.speed * 1e3:g} mm/s, "
                  "spin w = v / ((1 - s) r); means over the second half of the travel.", "",
                  "| slip | w (rad/s) | drawbar pull (N) | DP / W | torque (N m) | sinkage (mm) "
                  "| static sinkage (mm) | F_z (N) | RTF |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in wheels:
            lines.append(f"| {r.slip:g} | {r.spin:.3g} | {r.drawbar_pull:.3g} | {r.drawbar_pull / r.load:.3f} | "
                         f"{r.torque:.4g} | {r.sinkage * 1e3:.2f} | {r.sinkage_static * 1e3:.2f} | "
                         f"{r.vertical_force:.3g} | {r.rtf:.3g} |")
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


def file_stem(prefix: str, scale: float, quick: bool, length: int = 1, dt: float | None = None,
              substeps: int | None = None, travel: float | None = None) -> str:
    """A results file's name without its suffix: the scale, length, a dt, substeps or travel of
    its own and --quick say themselves."""
    return (prefix + (f"_scale{scale:g}" if scale != 1 else "") + (f"_length{length}" if length != 1 else "")
            + (f"_dt{dt:g}" if dt is not None else "") + (f"_substeps{substeps}" if substeps is not None else "")
            + (f"_travel{travel:g}" if travel is not None else "") + ("_quick" if quick else ""))


def write_files(out: Path, stem: str, text: str, meta: dict, plates, bekker, wheels) -> bool:
    """<stem>.md (the report ``text``), <stem>.json (``meta``, the Bekker fit, each plate's curve and
    each wheel's figures) and <stem>.png in ``out``; whether the plot was drawn (matplotlib)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.md").write_text(text)
    (out / f"{stem}.json").write_text(json.dumps({
        **meta, "bekker": bekker,
        "plates": [{"name": r.name, "b": r.width, "l": r.length, "sinkage": r.sinkage, "pressure": r.pressure,
                    "rtf": r.rtf} for r in plates or []],
        "wheels": [{k: getattr(r, k) for k in ("slip", "speed", "spin", "load", "drawbar_pull", "torque", "sinkage",
                                               "sinkage_static", "vertical_force", "sim_time", "wall_time")}
                   for r in wheels or []]}, indent=1))
    return draw(out / f"{stem}.png", plates, bekker, wheels)


def draw(path: Path, plates, bekker, wheels) -> bool:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    n = (1 if plates else 0) + (1 if wheels else 0)
    fig, axes = plt.subplots(1, n, figsize=(5.5 * n, 4), squeeze=False)
    ax = axes[0]
    i = 0
    if plates:
        for r in plates:
            z = np.asarray(r.sinkage)
            ax[i].plot(z * 1e3, np.asarray(r.pressure) / 1e3, ".", ms=3, label=f"{r.name} (b {r.width * 100:g} cm)")
            if bekker:
                zz = np.linspace(FIT_FROM, z.max(), 50)
                ax[i].plot(zz * 1e3, bekker["k"][r.name] * zz ** bekker["n"] / 1e3, "-", lw=1)
        ax[i].set(xlabel="sinkage (mm)", ylabel="pressure (kPa)", title=f"plate sinkage, n = {bekker['n']:.2f}")
        ax[i].legend()
        i += 1
    if wheels:
        s = [r.slip for r in wheels]
        ax[i].plot(s, [r.drawbar_pull for r in wheels], "o-", label="drawbar pull (N)")
        ax[i].plot(s, [r.torque * 100 for r in wheels], "s-", label="torque (N cm)")
        ax[i].plot(s, [r.sinkage * 1e3 for r in wheels], "^-", label="sinkage (mm)")
        ax[i].set(xlabel="slip", title="wheel at fixed slip")
        ax[i].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.terramechanics", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one fast plate pass each and two slips (a smoke run)")
    ap.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    ap.add_argument("--only", choices=("plate", "wheel"), help="run only the plates or only the wheel")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="grains this many times smaller than the shipped bed (1: the shipped bed; "
                         "0.25 ~200k grains, 0.15 ~930k)")
    ap.add_argument("--length", type=int, default=1,
                    help="the box this many times as long along x, the same grains and cross-section "
                         "(32: ~101k grains at scale 1), settled once like --scale's")
    ap.add_argument("--travel", type=float, default=None, help=f"m the wheel drives (default {WHEEL_TRAVEL:g})")
    ap.add_argument("--dt", type=float, default=None, help="the step instead of the scene's (scaled) one")
    ap.add_argument("--substeps", type=int, default=None, help="substeps a step instead of automatic")
    ap.add_argument("--slips", type=float, nargs="+", default=None, help=f"default {' '.join(map(str, SLIPS))}")
    ap.add_argument("--beds", type=Path, default=Path("output/beds"), help="where generated beds are kept")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    if not (0.05 <= args.scale <= 1.0):
        ap.error(f"--scale: must be in [0.05, 1], got {args.scale:g}")
    if args.length < 1:
        ap.error(f"--length: must be a whole number >= 1, got {args.length}")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        ap.error(f"--dt: must be a positive number of seconds, got {args.dt:g}")
    if args.substeps is not None and args.substeps < 1:
        ap.error(f"--substeps: must be >= 1, got {args.substeps}")
    travel = args.travel if args.travel is not None else (0.05 if args.quick else WHEEL_TRAVEL)
    room = wheel_room(args.length)
    if args.only != "plate" and not (math.isfinite(travel) and 0 < travel <= room):
        ap.error(f"--travel: must be in (0, {room:.3g}] m (the bed ahead of the wheel at --length "
                 f"{args.length}), got {travel:g}")
    slips = tuple(args.slips) if args.slips else ((0.2, 0.6) if args.quick else SLIPS)
    for s in slips:
        if not 0.0 <= s < 1.0:
            ap.error(f"--slips: each must be in [0, 1), got {s:g}")
    from .results_files import bench_device, device_tag
    device = bench_device(args.device)
    import warp as wp
    card = "cpu" if device == "cpu" else wp.get_device(device).name
    command = ("python -m impetus_ros.bench.terramechanics" + (" --quick" if args.quick else "")
               + (f" --device {args.device}" if device != "cpu" else "")
               + (f" --only {args.only}" if args.only else "")
               + (f" --scale {args.scale:g}" if args.scale != 1 else "")
               + (f" --length {args.length}" if args.length != 1 else "")
               + (f" --travel {travel:g}" if args.travel is not None else "")
               + (f" --dt {args.dt:g}" if args.dt is not None else "")
               + (f" --substeps {args.substeps}" if args.substeps is not None else ""))
    bed = bed_for(args.scale, args.beds, device, length=args.length)
    own = dict(length=args.length, dt=args.dt, substeps=args.substeps)
    from impetus_ros.physics.scene import SceneError

    def scene_world(path: Path):
        try:
            return make_world(path, args.scale, bed, device, **own)
        except SceneError as exc:  # --dt / --substeps past the stable limit
            ap.error(str(exc))
    plates = bekker = wheels = None
    world = None
    plate_speed = 0.05 if args.quick else PLATE_SPEED
    if args.only != "wheel":
        world = scene_world(PLATE_SCENE)
        print(f"plates: {world.count:,} grains from {world.started_from} on {device}", flush=True)
        world.step(1)  # compile or load the kernels before anything is timed
        world.reset()
        plates = []
        for name in PLATES:
            world.reset()
            run = press_plate(world, name, speed=plate_speed, depth=0.01 if args.quick else PLATE_DEPTH)
            plates.append(run)
            n, k, r2 = fit_power(run.sinkage, run.pressure)
            print(f"  {name}: b {run.width:g} m, {len(run.sinkage)} samples to {max(run.sinkage) * 1e3:.1f} mm, "
                  f"max p {max(run.pressure) / 1e3:.3g} kPa, n {n:.3f} (R² {r2:.3f}), RTF {run.rtf:.3g}",
                  flush=True)
        bekker = fit_bekker(plates)
    if args.only != "plate":
        world = scene_world(WHEEL_SCENE)
        control_steps = control_steps_for(world.dt, args.scale)  # the scene's period, in seconds
        print(f"wheel: {world.count:,} grains from {world.started_from} on {device}", flush=True)
        world.step(1)
        wheels = []
        for s in slips:
            world.reset()
            run = drive_wheel(world, s, travel=travel, sink_time=0.1 if args.quick else SINK_TIME,
                              control_steps=control_steps)
            wheels.append(run)
            print(f"  slip {s:g}: DP {run.drawbar_pull:.3g} N, torque {run.torque:.3g} N m, sinkage "
                  f"{run.sinkage * 1e3:.2f} mm (static {run.sinkage_static * 1e3:.2f}), "
                  f"F_z {run.vertical_force:.3g} N, RTF {run.rtf:.3g}", flush=True)
    text = report(card, command, args.scale, world.count, world.dt, world.substeps, plates, bekker, wheels,
                  length=args.length,
                  speed=plate_speed)
    stem = file_stem(f"terramechanics_{device_tag(device, card)}", args.scale, args.quick, args.length, args.dt,
                     args.substeps, args.travel)
    drawn = write_files(args.out, stem, text, {"device": device, "card": card, "scale": args.scale,
                                               "length": args.length, "grains": world.count, "dt": world.dt,
                                               "substeps": world.substeps}, plates, bekker, wheels)
    print(text)
    print(f"wrote {args.out / (stem + '.md')}" + (" and .png" if drawn else " (no matplotlib: no .png)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
