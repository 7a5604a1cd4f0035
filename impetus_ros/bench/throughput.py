"""Throughput: particle-steps per second, ours beside Warp's own example_dem.py.

    python -m impetus_ros.bench.throughput [--device cuda] [--sizes 10000 100000] [--steps 2048]

Every row of one size runs the same particles (a lattice of spacing 2r, 0.1 r jitter, resting on
the floor), the same number of timed steps of dt = 1e-4 s, on the same device, in one process.

The baseline is warp/examples/core/example_dem.py run as its authors run it: its kernels, the
64 substeps of a frame recorded once with wp.ScopedCapture and replayed (Warp captures on the
CPU too, since 1.19), the hash grid (128^3, cell 5 r) rebuilt once per frame outside the
capture, neighbours queried within 5 r (the skin that covers a frame of motion). Its constants
are tuned for r0 = 0.1 m and dt0 = 1/60/64 s; used at r = 0.01 m they make a different material
(the 7.5 mm cohesion reach becomes 0.75 r and the pile collapses into itself). So they are scaled
to r = 0.01 m and our dt by dimensional analysis, s = r / r0:

- lengths scale with r: cohesion reach 0.075 r (particles) and 0.2 r (ground), query and cell 5 r;
- mass scales with r^3 (the example's density);
- contact time / dt is held: k / m scales with (dt0 / dt)^2, so k = k0 s^3 (dt0 / dt)^2;
- the damping ratio is held: every viscous coefficient (normal damping, tangential viscosity of
  particles and of the ground) scales with s^3 dt0 / dt;
- Coulomb coefficients and gravity are kept.

With g and dt both fixed one group cannot be held as well: the overlap under a particle's own
weight over r, g m / (k r), is 1.9e-4 shipped and 2.8e-4 scaled; both are rigid contacts.

The example's ground force acts on the centre height (its spheres rest with centres on y = 0), so
its scene is placed one radius lower in its frame (y = our z - r): both floors' surfaces coincide
and "lowest centre / r" is measured from that surface in both. Its apply_forces holds the lengths
and ground coefficients as literals, so a copy with them as parameters runs here; at the shipped
constants it gives the shipped kernel's forces bit for bit (checked at start). contact_force and
integrate are the example's own.

Each run reports physical sanity beside its speed: mean neighbours within 2.05 r at the start and
after the run, and the lowest centre above the floor surface / r. A collapsing or sinking
baseline shows there (and is flagged), so a ratio is never taken against a different material.

Two more rows per device: the example exactly as shipped (its scene: 32x64x32 = 65,536 particles,
r 0.1 m, dt 1/3840 s, 15 m/s sideways launch; its kernels and constants untouched) and our kernel
on those same points (its mass and stiffness, restitution from its damping ratio, ground friction
0.5 for its sticking 1e5, no cohesion, our grid rebuilt every step).

Results go to impetus_ros/bench/results/throughput_<device>.{md,json}.
"""
from __future__ import annotations

import argparse
import inspect
import json
import math
import platform
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.physics import World, load_scene
from impetus_ros.physics.scene import OLD_GRID_KEY

from .bandwidth import copy_bandwidth, state_bytes
from .results_files import bench_device, device_tag
from .source_commit import source_commit

RESULTS = Path(__file__).parent / "results"
RADIUS = 0.01
DT = 1e-4
SUBSTEPS = 64  # the example's substeps per frame: its capture and grid-rebuild unit
NEAR = 2.05  # neighbour-count reach, in radii: touching spheres and little more


# ---- the example's constants (warp/examples/core/example_dem.py) ---------------------------------
SHIPPED = {"radius": 0.1, "dt": 1.0 / 60.0 / SUBSTEPS, "inv_mass": 64.0, "k_contact": 8000.0,
           "k_damp": 2.0, "k_friction": 1.0, "k_mu": 100000.0, "cohesion_particle": 0.0075,
           "cohesion_ground": 0.02, "ground_k_f": 100.0, "ground_mu": 0.5, "reach": 5.0,
           "lattice": (32, 64, 32), "lower": (0.0, 0.5, 0.0), "velocity": (0.0, 0.0, 15.0)}
# Literals the copy below turns into parameters: if the installed example changed them, the
# scaling above no longer describes it.
_SHIPPED_SOURCE = ["cohesion_ground = 0.02", "cohesion_particle = 0.0075",
                   "contact_force(n, v, c, k_contact, k_damp, 100.0, 0.5)", "radius * 5.0",
                   "self.k_contact = 8000.0", "self.k_damp = 2.0", "self.k_friction = 1.0",
                   "self.k_mu = 100000.0", "self.inv_mass = 64.0", "self.point_radius = 0.1",
                   "self.sim_substeps = 64", "self.grid_cell_size = self.point_radius * 5.0"]


def scaled_constants(radius: float, dt: float) -> dict:
    """The example's constants at ``radius`` and ``dt`` (rules in the module docstring)."""
    c = SHIPPED
    s = radius / c["radius"]
    t = c["dt"] / dt
    visc = s ** 3 * t  # viscous coefficients: mass / time
    return {"radius": radius, "dt": dt, "inv_mass": c["inv_mass"] / s ** 3,
            "k_contact": c["k_contact"] * s ** 3 * t * t, "k_damp": c["k_damp"] * visc,
            "k_friction": c["k_friction"] * visc, "k_mu": c["k_mu"],
            "cohesion_particle": c["cohesion_particle"] * s, "cohesion_ground": c["cohesion_ground"] * s,
            "ground_k_f": c["ground_k_f"] * visc, "ground_mu": c["ground_mu"], "reach": c["reach"]}


def groups(c: dict) -> dict:
    """Dimensionless groups of a constant set: what the scaling holds, and the one it cannot."""
    m = 1.0 / c["inv_mass"]
    m_eff = 0.5 * m
    return {"contact_time_over_dt": math.pi * math.sqrt(m_eff / c["k_contact"]) / c["dt"],
            "damping_ratio": c["k_damp"] / (2.0 * math.sqrt(c["k_contact"] * m_eff)),
            "cohesion_over_r": c["cohesion_particle"] / c["radius"],
            "weight_overlap_over_r": 9.8 * m / (c["k_contact"] * c["radius"])}


def _example():
    from warp.examples.core import example_dem as ex

    src = inspect.getsource(ex)
    missing = [s for s in _SHIPPED_SOURCE if s not in src]
    if missing:
        raise RuntimeError(f"warp's example_dem.py no longer holds {missing}: update SHIPPED")
    return ex


def _forces_kernel():
    ex = _example()

    @wp.kernel
    def apply_forces_scaled(grid: wp.uint64, particle_x: wp.array(dtype=wp.vec3),
                            particle_v: wp.array(dtype=wp.vec3), particle_f: wp.array(dtype=wp.vec3),
                            radius: float, k_contact: float, k_damp: float, k_friction: float,
                            k_mu: float, cohesion_ground: float, cohesion_particle: float,
                            ground_k_f: float, ground_mu: float, reach: float):
        # example_dem.apply_forces, its literals as parameters; nothing else changed
        tid = wp.tid()
        i = wp.hash_grid_point_id(grid, tid)
        x = particle_x[i]
        v = particle_v[i]
        f = wp.vec3()
        n = wp.vec3(0.0, 1.0, 0.0)
        c = wp.dot(n, x)
        if c < cohesion_ground:
            f = f + ex.contact_force(n, v, c, k_contact, k_damp, ground_k_f, ground_mu)
        neighbors = wp.hash_grid_query(grid, x, radius * reach)
        for index in neighbors:
            if index != i:
                n = x - particle_x[index]
                d = wp.length(n)
                err = d - radius * 2.0
                if err <= cohesion_particle:
                    n = n / d
                    vrel = v - particle_v[index]
                    f = f + ex.contact_force(n, vrel, err, k_contact, k_damp, k_friction, k_mu)
        particle_f[i] = f

    return ex, apply_forces_scaled


@wp.kernel
def _count_near(grid: wp.uint64, x: wp.array(dtype=wp.vec3), d: float, out: wp.array(dtype=wp.int32)):
    i = wp.tid()
    xi = x[i]
    k = int(0)
    for j in wp.hash_grid_query(grid, xi, d):
        if j != i and wp.length(xi - x[j]) < d:
            k += 1
    out[i] = k


def mean_neighbours(points: np.ndarray, radius: float, device) -> float:
    d = NEAR * radius
    x = wp.array(np.ascontiguousarray(points, dtype=np.float32), dtype=wp.vec3, device=device)
    grid = wp.HashGrid(128, 128, 128, device=device)
    grid.build(x, d)
    out = wp.zeros(len(x), dtype=wp.int32, device=device)
    wp.launch(_count_near, dim=len(x), inputs=[grid.id, x, d, out], device=device)
    return float(out.numpy().mean())


def sanity(points_start, points_end, radius, floor_height, device, has_floor=True) -> dict:
    """Neighbours within 2.05 r (start, end) and the lowest centre above the floor surface / r."""
    nb0 = mean_neighbours(points_start, radius, device)
    nb1 = mean_neighbours(points_end, radius, device)
    low = float(floor_height(points_end).min()) / radius
    # 12 is the most touching neighbours a sphere can have; a centre less than half a radius
    # above the floor has sunk into it
    ok = nb1 <= 12.0 and (low >= 0.5 or not has_floor)
    return {"neighbours_start": nb0, "neighbours_end": nb1, "lowest_centre_over_r": low,
            "physical": ok}


def lattice(n: int, radius: float, seed: int = 42) -> np.ndarray:
    """~n centres on a cubic lattice of spacing 2r with 0.1 r jitter (as example_dem does), z-up,
    the bottom layer touching the floor z = 0."""
    side = int(round(n ** (1 / 3)))
    dims = (side, side, max(1, n // (side * side)))
    idx = np.indices(dims).reshape(3, -1).T[:n]
    rng = np.random.default_rng(seed)
    return (idx * 2 * radius + radius + rng.random(idx.shape) * 0.1 * radius).astype(np.float64)


def shipped_points() -> np.ndarray:
    """The example's own start (its particle_grid), y-up."""
    c = SHIPPED
    r, (dx, dy, dz) = c["radius"], c["lattice"]
    rng = np.random.default_rng(42)
    g = np.meshgrid(np.linspace(0, dx, dx), np.linspace(0, dy, dy), np.linspace(0, dz, dz))
    p = np.array((g[0], g[1], g[2])).T * r * 2.0 + np.array(c["lower"])
    p = p + rng.random(size=p.shape) * r * 0.1
    return p.reshape((-1, 3))


def timed_frames(frame, sync, frames: int) -> tuple[float, float]:
    """Total wall seconds of ``frames`` calls of ``frame`` (a frame = SUBSTEPS steps) and the
    median frame's. One frame before, untimed, loads the kernels and makes the first grid. Each
    frame is synchronised (ours does so anyway; the example loses a launch's worth of overlap per
    64 steps), so a frame that another process interrupted can be left out by the median: the
    CPU here is shared."""
    frame()
    sync()
    walls = []
    for _ in range(frames):
        t0 = time.perf_counter()
        frame()
        sync()
        walls.append(time.perf_counter() - t0)
    return float(sum(walls)), float(np.median(walls))


# ---- the example ----------------------------------------------------------------------------------
class ExampleRun:
    """example_dem's step loop: grid.build per frame, then the captured 64 substeps."""

    def __init__(self, points_yup, velocity, c: dict, device, shipped_kernel: bool):
        ex, scaled = _forces_kernel()
        self.c, self.device = c, device
        with wp.ScopedDevice(device):
            self.x = wp.array(points_yup.astype(np.float32), dtype=wp.vec3)
            self.v = wp.array(np.broadcast_to(np.asarray(velocity, np.float32), points_yup.shape).copy(),
                              dtype=wp.vec3)
            self.f = wp.zeros_like(self.v)
            self.grid = wp.HashGrid(128, 128, 128)
        if shipped_kernel:  # untouched: its literals are the shipped constants
            self.forces = (ex.apply_forces, [c["radius"], c["k_contact"], c["k_damp"],
                                             c["k_friction"], c["k_mu"]])
        else:
            self.forces = (scaled, [c["radius"], c["k_contact"], c["k_damp"], c["k_friction"],
                                    c["k_mu"], c["cohesion_ground"], c["cohesion_particle"],
                                    c["ground_k_f"], c["ground_mu"], c["reach"]])
        self.integrate = ex.integrate
        self.graph = None

    def simulate(self):
        kernel, consts = self.forces
        for _ in range(SUBSTEPS):
            wp.launch(kernel, dim=len(self.x), inputs=[self.grid.id, self.x, self.v, self.f, *consts],
                      device=self.device)
            wp.launch(self.integrate, dim=len(self.x),
                      inputs=[self.x, self.v, self.f, (0.0, -9.8, 0.0), self.c["dt"],
                              self.c["inv_mass"]], device=self.device)

    def frame(self):
        self.grid.build(self.x, self.c["radius"] * self.c["reach"])
        if self.graph is None:  # first frame: plain launches load the kernels; then record
            self.simulate()  # (recording runs nothing, on the CPU as on CUDA)
            with wp.ScopedCapture(device=self.device) as cap:
                self.simulate()
            self.graph = cap.graph
            return
        wp.capture_launch(self.graph)


def check_copy(device):
    """The parameterised copy gives the shipped kernel's forces at the shipped constants."""
    ex, scaled = _forces_kernel()
    c = SHIPPED
    with wp.ScopedDevice(device):
        x = wp.array(shipped_points().astype(np.float32), dtype=wp.vec3)
        v = wp.array(np.random.default_rng(1).normal(size=(len(x), 3)).astype(np.float32), dtype=wp.vec3)
        grid = wp.HashGrid(128, 128, 128)
        grid.build(x, c["radius"] * c["reach"])
        f0, f1 = wp.zeros_like(x), wp.zeros_like(x)
        base = [grid.id, x, v]
        k = [c["radius"], c["k_contact"], c["k_damp"], c["k_friction"], c["k_mu"]]
        wp.launch(ex.apply_forces, dim=len(x), inputs=[*base, f0, *k])
        wp.launch(scaled, dim=len(x), inputs=[*base, f1, *k, c["cohesion_ground"],
                                              c["cohesion_particle"], c["ground_k_f"],
                                              c["ground_mu"], c["reach"]])
        if not np.array_equal(f0.numpy(), f1.numpy()):
            raise RuntimeError("the parameterised apply_forces differs from example_dem's")


def run_example(points_zup, device, steps, c, shipped=False, velocity=(0.0, 0.0, 0.0)):
    r = c["radius"]
    # its y-up frame, its ground under the centres: one radius lower (see the docstring)
    pts = points_zup[:, [0, 2, 1]] - np.array([0.0, r, 0.0])
    run = ExampleRun(pts, velocity, c, device, shipped_kernel=shipped)
    wall, frame = timed_frames(run.frame, lambda: wp.synchronize_device(device), steps // SUBSTEPS)
    end = run.x.numpy().astype(np.float64)
    return {"stages": f"grid_build every {SUBSTEPS} -> graph[{SUBSTEPS} x (apply_forces -> integrate)]",
            "steps": steps // SUBSTEPS * SUBSTEPS, "wall": wall, "median_frame": frame,
            "pps": len(pts) * SUBSTEPS / frame, "pps_total": len(pts) * steps / wall,
            "dropped": 0, "substeps": 1,
            **sanity(pts, end, r, lambda p: p[:, 1] + r, device)}


# ---- ours -----------------------------------------------------------------------------------------
def scene(points, solver, grid, planes=True, ball=True, friction=True, device="cpu"):
    lo, hi = points.min(axis=0), points.max(axis=0)
    world = {"dt": DT, "solver": solver, "neighbours": OLD_GRID_KEY[grid], "device": device}
    if grid == "slots":  # fixed grid sized to the domain, with room for the pile to spread
        cell = 2 * RADIUS
        margin = np.array([hi[0] - lo[0] + 0.3, hi[1] - lo[1] + 0.3, 4 * cell])  # 3x as wide
        dims = [int(np.ceil((h - a + 2 * m) / cell)) for a, h, m in zip(lo, hi, margin)]
        world["slots_grid"] = {"dims": dims, "lower": (lo - margin).tolist(), "cell_size": cell,
                               "slots_per_cell": 4}
    s = {"world": world,
         "material": {"restitution": 0.5, "friction": 0.3 if friction else 0.0, "stiffness": 2e3},
         "particles": []}
    if planes:
        s["planes"] = [{"normal": [0, 0, 1], "offset": 0.0}]
    if ball:
        top = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2] + 5.5 * RADIUS]  # resting on top
        s["control_sphere"] = {"position": top, "radius": 5 * RADIUS}
    return load_scene(s).with_particles(points, RADIUS)


def run_world(w: World, points, device, steps, has_floor=True):
    wall, frame = timed_frames(lambda: w.step(SUBSTEPS), lambda: wp.synchronize_device(device),
                               steps // SUBSTEPS)
    r = float(w.radius.min())
    st = w.stats()
    return {"stages": " -> ".join(w.stages), "steps": steps // SUBSTEPS * SUBSTEPS, "wall": wall,
            "median_frame": frame, "pps": w.count * SUBSTEPS / frame,
            "pps_total": w.count * steps / wall, "dropped": st["dropped_particles"],
            "substeps": w.substeps, "bytes_per_particle": state_bytes(w),
            "neighbour_rebuilds": st["neighbour_rebuilds"],
            **sanity(points, w.positions().astype(np.float64), r, lambda p: p[:, 2], device,
                     has_floor)}


def run_ours(points, device, cfg, steps):
    w = World.from_scene(scene(points, device=device, **cfg))
    return run_world(w, points, device, steps, has_floor=cfg.get("planes", True))


def run_ours_shipped(device, steps):
    """Our kernel on the example's own points: its mass, stiffness and damping ratio."""
    c = SHIPPED
    g = groups(c)
    zeta = g["damping_ratio"]
    e = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))  # restitution of that damping
    pts = shipped_points()[:, [0, 2, 1]] + np.array([0.0, 0.0, c["radius"]])  # z-up, same floor
    vel = np.asarray(c["velocity"])[[0, 2, 1]]
    s = load_scene({"world": {"dt": c["dt"], "solver": "dem", "neighbours": "verlet_list", "device": device},
                    "material": {"restitution": e, "friction": c["ground_mu"],
                                 "stiffness": c["k_contact"]},
                    "planes": [{"normal": [0, 0, 1], "offset": 0.0}], "particles": []})
    s = s.with_particles(pts, c["radius"], mass=1.0 / c["inv_mass"],
                         velocity=np.broadcast_to(vel, pts.shape))
    return run_world(World.from_scene(s), pts, device, steps)


CONFIGS = [  # (label, kwargs for our scene; grid: sorted is the Verlet list, as world.grid named it)
    ("dem sorted", dict(solver="dem", grid="sorted")),
    ("dem slots", dict(solver="dem", grid="slots")),
    ("impulse sorted", dict(solver="impulse", grid="sorted")),
    ("impulse slots", dict(solver="impulse", grid="slots")),
    ("dem sorted, no friction", dict(solver="dem", grid="sorted", friction=False)),
    ("dem sorted, particles only", dict(solver="dem", grid="sorted", planes=False, ball=False,
                                        friction=False)),
]
BASELINE = "warp example_dem, scaled to r (as its authors run it)"


def _line(n, label, r, ratio=None):
    flag = "" if r["physical"] else "  NOT PHYSICAL"
    rt = f"  x{ratio:.2f}" if ratio is not None else ""
    if "vs_previous" in r:
        rt += f" (x{r['vs_previous']:.2f} previous)"
    if "bandwidth_fraction" in r:
        rt += f"  {100 * r['bandwidth_fraction']:.1f}% bw"
    return (f"N={n:>8d}  {label:52s} {r['pps']:10.3e} particle-steps/s{rt}  "
            f"nb {r['neighbours_start']:.2f}->{r['neighbours_end']:.2f}  "
            f"low {r['lowest_centre_over_r']:.2f} r{flag}"
            + (f"  dropped {r['dropped']}" if r["dropped"] else ""))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None, help="cpu | cuda | cuda:N (default: cuda if present)")
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--steps", type=int, default=None,
                    help=f"timed steps per run, a multiple of {SUBSTEPS}")
    ap.add_argument("--shipped-steps", type=int, default=None,
                    help="timed steps of the as-shipped scene (0: skip it)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--from-json", type=Path, default=None, help="only rewrite the md from a json")
    args = ap.parse_args(argv)
    if args.from_json:
        d = json.loads(args.from_json.read_text())
        return write(d["meta"], d["rows"], args.out)
    device = bench_device(args.device)
    cuda = device.startswith("cuda")
    sizes = args.sizes or ([10_000, 100_000, 1_000_000, 4_000_000] if cuda else [1000, 4000, 16000])
    steps = args.steps or (2048 if cuda else 1024)
    shipped_steps = args.shipped_steps if args.shipped_steps is not None else (2048 if cuda else 256)
    if steps % SUBSTEPS or shipped_steps % SUBSTEPS:
        raise SystemExit(f"--steps and --shipped-steps must be multiples of {SUBSTEPS}")
    card = wp.get_device(device).name
    check_copy(device)
    bw = copy_bandwidth(device) if cuda else None
    c = scaled_constants(RADIUS, DT)
    print(f"device: {device} ({card}); warp {wp.__version__}; r {RADIUS} m, dt {DT} s, "
          f"{steps} timed steps per run")
    print("example constants scaled to r:", {k: round(v, 6) for k, v in c.items()})
    print("groups shipped:", {k: round(v, 6) for k, v in groups(SHIPPED).items()})
    print("groups scaled: ", {k: round(v, 6) for k, v in groups(c).items()})
    rows = []
    for n in sizes:
        points = lattice(n, RADIUS)
        n = len(points)
        r = run_example(points, device, steps, c)
        base = r["pps"]
        rows.append({"n": n, "config": BASELINE, **r})
        print(_line(n, BASELINE, r))
        for label, cfg in CONFIGS:
            r = run_ours(points, device, cfg, steps)
            r["vs_example"] = r["pps"] / base
            if bw:
                r["bandwidth_fraction"] = r["pps"] * r["bytes_per_particle"] / bw
            rows.append({"n": n, "config": label, **r})
            print(_line(n, label, r, r["vs_example"]))
    if shipped_steps:
        pts = shipped_points()
        n = len(pts)
        zup = pts[:, [0, 2, 1]] + np.array([0.0, 0.0, SHIPPED["radius"]])  # run_example undoes this
        r = run_example(zup, device, shipped_steps, SHIPPED, shipped=True, velocity=SHIPPED["velocity"])
        base = r["pps"]
        label = "warp example_dem exactly as shipped (its scene)"
        rows.append({"n": n, "config": label, **r})
        print(_line(n, label, r))
        r = run_ours_shipped(device, shipped_steps)
        r["vs_example"] = r["pps"] / base
        label = "dem sorted on the shipped scene's points"
        rows.append({"n": n, "config": label, **r})
        print(_line(n, label, r, r["vs_example"]))
    meta = {"device": device, "card": card, "warp": wp.__version__, "host": platform.node(),
            "commit": source_commit(),
            "timing": "median 64-step frame, each frame synchronised (mean of all: pps_total)",
            "date": time.strftime("%Y-%m-%d %H:%M"), "radius": RADIUS, "dt": DT, "steps": steps,
            "shipped_steps": shipped_steps, "example_scaled": c, "copy_bandwidth": bw,
            "groups_shipped": groups(SHIPPED), "groups_scaled": groups(c)}
    write(meta, rows, args.out)


def write(meta, rows, out: Path):
    card, device = meta["card"], meta["device"]
    tag = device_tag(device, card)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"throughput_{tag}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    gs, gc = meta["groups_shipped"], meta["groups_scaled"]
    lines = [f"Throughput on **{card}** ({device}), warp {meta['warp']}, commit "
             f"{meta.get('commit')}, {meta['date']}. "
             f"particle-steps/s (higher is better), {meta['steps']} timed steps of "
             f"{meta['dt']:g} s per run after one untimed 64-step frame (as-shipped rows: "
             f"{meta['shipped_steps']} steps of its own dt); rate from the {meta['timing']}. "
             "Ratio = ours / the example row of the "
             "same N (same particles, steps, device, process). The example is run as its authors "
             "run it (64 substeps graph-captured, grid rebuilt per frame, 5 r query) with its "
             "constants scaled to r by the rules in `throughput.py`: contact time / dt "
             f"{gs['contact_time_over_dt']:.1f} shipped, {gc['contact_time_over_dt']:.1f} scaled; "
             f"damping ratio {gs['damping_ratio']:.3f}, {gc['damping_ratio']:.3f}; cohesion reach "
             f"/ r {gs['cohesion_over_r']:.3f}, {gc['cohesion_over_r']:.3f}; own-weight overlap / r "
             f"{gs['weight_overlap_over_r']:.1e}, {gc['weight_overlap_over_r']:.1e}.", "",
             "Sanity: `nb` = mean neighbours within 2.05 r at the start -> after the run; `low` = "
             "lowest centre above the floor surface / r after the run (about 1 at rest; "
             "'particles only' has no floor and falls). `physical`: nb <= 12 and low >= 0.5. "
             "`dropped`: particles the slots grid lost at the end (its speed then covers fewer "
             "contacts). `/ previous`: dem sorted over the step before graphs, the register cap and "
             "the neighbour list; that step is no longer built, so only results written while it "
             "was (from their json) fill this column. `of copy bw`: the bytes of a particle's own "
             "state a step reads and writes x particle-steps/s, over a same-run copy kernel's "
             + (f"{meta['copy_bandwidth'] / 1e12:.2f} TB/s" if meta.get("copy_bandwidth") else "rate (GPU only)")
             + " (neighbour reads not counted).", "",
             "| N | configuration | stages | particle-steps/s | ours / example | / previous | "
             "of copy bw | nb | low | physical | dropped |",
             "|---:|---|---|---:|---:|---:|---:|---:|---:|---|---:|"]
    for r in rows:
        ratio = f"{r['vs_example']:.2f}" if "vs_example" in r else "1 (baseline)"
        prev = f"{r['vs_previous']:.2f}" if "vs_previous" in r else ""
        bw = f"{100 * r['bandwidth_fraction']:.1f}%" if r.get("bandwidth_fraction") else ""
        lines.append(f"| {r['n']} | {r['config']} | `{r['stages']}` | {r['pps']:.3e} | {ratio} | "
                     f"{prev} | {bw} | "
                     f"{r['neighbours_start']:.2f} -> {r['neighbours_end']:.2f} | "
                     f"{r['lowest_centre_over_r']:.2f} | {'yes' if r['physical'] else 'NO'} | "
                     f"{r['dropped']} |")
    (out / f"throughput_{tag}.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / f'throughput_{tag}.md'}")


if __name__ == "__main__":
    main()
