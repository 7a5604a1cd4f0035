"""The plate-sinkage and wheel-at-fixed-slip measurements of bench/terramechanics.py, run in
Chrono DEM-Engine (DEME, `pip install "deme[cuda12]"`, written against 3.0.19) on the same bed.

    python -m impetus_ros.bench.peers.deme_terramechanics [--bed PATH] [--scale S] [--gpu N]
                                                          [--quick] [--only plate|wheel] [--out DIR]

Written from DEME's own Python demos and API (its wheel's docstrings,
src/demo/pyDEME_WheelDPSimplified.py, python/demos/ball_drop.py) and run on an NVIDIA H200 (the
offline install: peers/offline/README.md). Its figures go to results/terramechanics_deme_<card>.md
with the same tables as ours (terramechanics.report), so the two files compare row by row;
peers/terra_compare.py sets them side by side.

What is the same as ours, taken from the same files, not restated here:
  - the grains: the saved bed's positions and radii (terramechanics.bed_grains: numpy reads the
    .npz; no Warp), at rest, one DEME sphere type per radius, mass from the scene's density;
  - the material (config/plate_sinkage.yaml's material: E, nu, e as CoR, mu, mu_r as Crr,
    density) and gravity; the time step (world.dt of the scene, times --scale), fixed;
  - the box: DEME's domain with "top_open" bounding planes on the inner faces of our floor and
    walls (terramechanics.box_inside); the plate and the wheel from the scene's collider entries
    (a box and a cylinder, written as Wavefront meshes: 12 triangles, and WHEEL_SEGMENTS sides);
  - the protocol: the plate's start (1 mm above the highest grain under it), its approach and
    pressing speeds and depth, the sample interval; the wheel's load (its weight: mass W / g),
    sink-in time, forward speed, the spin w = v / ((1 - s) r), travel and control period; the
    surface the sinkage is measured from (terramechanics.surface_of on the bed's grains).
What differs, and is DEME's own:
  - tool and wall contacts: DEME gives meshes and planes a material; they get RIGID_E = 1000 x the
    grains' E (our colliders are rigid: E* = E / (1 - nu^2)), with the grains' nu, CoR, mu, Crr
    so a pair's mean is the grains' value;
  - the plate is dictated (prescribed velocity, no response); the wheel's forward speed and spin
    are prescribed and its height left to DEME's integrator (ours integrates M z'' = F_z - W from
    the wrench every CONTROL_STEPS steps);
  - forces are DEME's contact accelerations times the mass (Tracker.ContactAcc, ContactAngAccLocal
    times the wheel's moment of inertia about its axis), read every READ_STEPS steps and averaged
    over each sample (ours: the impulse summed on the device over the interval);
  - the contact law, as DEME 3.0.19's share/DEME/kernel/DEMCustomizablePolicies/
    FullHertzianForceModel.cu has it: rolling resistance is a "torque-only force" Crr |F_n| at the
    contact point along v_rot = rotVelCPB - rotVelCPA (Schwartz), left out of contacts shorter than
    a collision time; ours is EPSD (Ai et al. 2011: a rotational spring capped at mu_r R* F_n). On
    a wall both resist rolling, up to mu_r R F_n. Between two grains DEME's v_rot is the contact
    points' velocity from spin alone, R_A w_A x n + R_B w_B x n (n from B to A), and both grains
    get the moment -Crr |F_n| R along it (ForceInKernelReductionStrat.cu applies the force at A's
    contact point and its negative at B's): it damps their common spin, the spin part of their
    slip, not their relative rolling w_A - w_B (EPSD's), and two grains rolling on each other
    like gears (w_A = -w_B, equal radii) feel none of it. Its
    normal dashpot is 2 sqrt(5/6) beta sqrt(S_n m*), which rebounds e = 0.5 at ~0.55 (ours is solved
    for the exact e: docs/physics.md); its tangential dashpot takes m*, ours the contact point's m_t.
Timing: the wall time of each run's pressing or driving (reads included), over its simulated
time, is the real-time factor, as ours; DEME's Initialize (its JIT compile: set
DEME_PERSISTENT_JITIFY_CACHE to a file to keep it between runs) is timed and listed apart.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import terramechanics as tm

RIGID_E = 1000.0  # x the grains' Young's modulus: the walls, the plate and the wheel
READ_STEPS = 5  # steps between DEME's force reads (it reports the last step's contact acceleration)
WHEEL_SEGMENTS = 90  # sides of the wheel's mesh
PLATE_FAMILY, PRESS_FAMILY = 10, 11
SINK_FAMILY, DRIVE_FAMILY = 20, 21


# ---- meshes -------------------------------------------------------------------------------------

def write_obj(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> Path:
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)


def box_mesh(size) -> tuple[np.ndarray, np.ndarray]:
    """A box of full edge lengths ``size`` centred at the origin, triangles wound outward."""
    hx, hy, hz = (float(s) / 2 for s in size)
    v = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    # vertex index = 4 ix + 2 iy + iz
    quads = [(0, 1, 3, 2), (4, 6, 7, 5),  # -x, +x
             (0, 4, 5, 1), (2, 3, 7, 6),  # -y, +y
             (0, 2, 6, 4), (1, 5, 7, 3)]  # -z, +z
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return v, np.array(tris)


def cylinder_mesh(radius: float, width: float, segments: int = WHEEL_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder with its axis along y (the wheel's), centred at the origin, wound outward."""
    a = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(a), np.zeros_like(a), radius * np.sin(a)], axis=1)
    lo, hi = ring + [0, -width / 2, 0], ring + [0, width / 2, 0]
    v = np.vstack([lo, hi, [[0, -width / 2, 0], [0, width / 2, 0]]])
    c_lo, c_hi = 2 * segments, 2 * segments + 1
    tris = []
    for i in range(segments):
        j = (i + 1) % segments
        tris += [(i, j, segments + j), (i, segments + j, segments + i)]  # side
        tris += [(c_lo, j, i), (c_hi, segments + i, segments + j)]  # caps
    v, t = np.array(v), np.array(tris)
    # wind every triangle outward: its normal away from the centre of the solid
    for k, (p, q, r) in enumerate(t):
        n = np.cross(v[q] - v[p], v[r] - v[p])
        if n @ ((v[p] + v[q] + v[r]) / 3) < 0:
            t[k] = (p, r, q)
    return v, t


# ---- the solver ---------------------------------------------------------------------------------

def material_of(raw: dict) -> dict:
    from impetus_ros.physics.scene import SceneError
    m = raw.get("material") or {}
    if m.get("model") != "hertz_mindlin":
        raise SceneError(f"material.model: DEME's default model is Hertz-Mindlin; the scene's is "
                         f"{m.get('model', 'linear')}")
    return {"E": float(m["youngs_modulus"]), "nu": float(m["poisson_ratio"]), "CoR": float(m["restitution"]),
            "mu": float(m["friction"]), "Crr": float(m.get("rolling_friction", 0.0)),
            "density": float(m["density"])}


def new_solver(deme, gpu: int, raw: dict, positions, radii, dt: float, grain_rolling: float | None = None):
    """A DEME solver holding the bed: domain, walls, grains, gravity, step. Returns (solver,
    rigid material) before any tool is added. ``grain_rolling``: Crr between two grains instead
    of the material's (a pair value; the walls and the tools keep the material's)."""
    mat = material_of(raw)
    try:
        sim = deme.DEMSolver([gpu])
    except TypeError:  # an older signature: the number of GPUs
        sim = deme.DEMSolver(1)
    sim.SetVerbosity("ERROR")
    grains = sim.LoadMaterial({k: mat[k] for k in ("E", "nu", "CoR", "mu", "Crr")})
    rigid = sim.LoadMaterial({"E": RIGID_E * mat["E"], "nu": mat["nu"], "CoR": mat["CoR"], "mu": mat["mu"],
                              "Crr": mat["Crr"]})
    if grain_rolling is not None:
        sim.SetMaterialPropertyPair("Crr", grains, grains, float(grain_rolling))
    (x0, x1), (y0, y1), (z0, z1) = tm.box_inside(raw)
    sim.InstructBoxDomainDimension((x0, x1), (y0, y1), (z0, z1))
    sim.InstructBoxDomainBoundingBC("top_open", rigid)
    types = {}
    for r in np.unique(radii):
        types[float(r)] = sim.LoadSphereType(mat["density"] * 4.0 / 3.0 * math.pi * float(r) ** 3, float(r), grains)
    sim.AddClumps([types[float(r)] for r in radii], [list(map(float, p)) for p in positions])
    sim.SetGravitationalAcceleration([float(g) for g in raw["world"].get("gravity", [0.0, 0.0, -tm.G])])
    sim.SetInitTimeStep(dt)
    sim.SetMaxVelocity(5.0)
    sim.SetErrorOutVelocity(100.0)
    return sim, rigid


def initialize(sim) -> float:
    t0 = time.perf_counter()
    sim.Initialize()
    return time.perf_counter() - t0


def deme_duration(steps: int, dt: float) -> float:
    """What DoDynamics is asked for to make exactly ``steps`` steps: DEME's loop adds its float32
    step while its time is below the duration asked for, so a whole number of steps asked for
    makes one more."""
    return (steps - 0.5) * float(np.float32(dt))


def advance(sim, steps: int, dt: float):
    sim.DoDynamicsThenSync(deme_duration(steps, dt))


# ---- the two measurements -----------------------------------------------------------------------

def plate_run(deme, gpu: int, raw: dict, bed: Path, name: str, speed: float, depth: float, workdir: Path,
              grain_rolling: float | None = None):
    """One plate pressed as terramechanics.press_plate does; (PlateRun, Initialize seconds)."""
    _, item = tm.collider_entry(raw, name, "box")
    sx, sy, thick = (float(v) for v in item["shape"]["box"]["size"])
    x0, y0 = float(item["position"][0]), float(item["position"][1])
    b, length = min(sx, sy), max(sx, sy)
    positions, radii = tm.bed_grains(bed)
    xr, yr = (x0 - sx / 2, x0 + sx / 2), (y0 - sy / 2, y0 + sy / 2)
    surface = tm.surface_of(positions, radii, xr, yr)
    top = tm.highest_top(positions, radii, xr, yr)
    bottom0 = max(surface, top) + tm.PLATE_GAP
    dt = float(raw["world"]["dt"])
    sim, rigid = new_solver(deme, gpu, raw, positions, radii, dt, grain_rolling)
    mesh = write_obj(workdir / f"{name}.obj", *box_mesh((sx, sy, thick)))
    plate = sim.AddWavefrontMeshObject(str(mesh), rigid)
    mass = 1.0  # dictated: the mass only turns its contact acceleration back into a force
    plate.SetMass(mass)
    plate.SetMOI([mass * (sy ** 2 + thick ** 2) / 12, mass * (sx ** 2 + thick ** 2) / 12,
                  mass * (sx ** 2 + sy ** 2) / 12])
    plate.SetFamily(PLATE_FAMILY)
    plate.SetInitPos([x0, y0, bottom0 + thick / 2])
    sim.SetFamilyPrescribedLinVel(PLATE_FAMILY, "0", "0", f"{-tm.APPROACH_SPEED:.9g}")
    sim.SetFamilyPrescribedAngVel(PLATE_FAMILY, "0", "0", "0")
    sim.SetFamilyPrescribedLinVel(PRESS_FAMILY, "0", "0", f"{-speed:.9g}")
    sim.SetFamilyPrescribedAngVel(PRESS_FAMILY, "0", "0", "0")
    tracker = sim.Track(plate)
    init = initialize(sim)
    run = tm.PlateRun(name, b, length, surface)
    k = max(1, round(tm.SAMPLE_TIME / dt))
    reads = max(1, k // READ_STEPS)
    sim_time = 0.0

    def sample(v: float) -> float:
        nonlocal sim_time
        fz = 0.0
        for _ in range(reads):
            advance(sim, k // reads, dt)
            fz += float(tracker.ContactAcc()[2]) * mass
        fz /= reads
        sim_time += reads * (k // reads) * dt
        bottom = float(tracker.Pos()[2]) - thick / 2
        mid = bottom + 0.5 * v * k * dt
        if mid > top:
            run.force_before_contact = max(run.force_before_contact, abs(fz))
        run.sinkage.append(surface - mid)
        run.pressure.append(fz / (b * length))
        return bottom

    t0 = time.perf_counter()
    for _ in range(max(0, math.floor((bottom0 - surface - tm.APPROACH_TO) / (tm.APPROACH_SPEED * dt * k)))):
        sample(tm.APPROACH_SPEED)
    sim.ChangeFamily(PLATE_FAMILY, PRESS_FAMILY)
    # a plate DEME does not move (a prescription it ignored) would loop forever: twice the samples
    # its prescribed speed needs is the bound
    bound = 2 * math.ceil((bottom0 - surface + depth) / (speed * dt * k)) + 10
    while surface - sample(speed) < depth:
        bound -= 1
        if bound < 0:
            raise RuntimeError(f"{name}: DEME's plate is not where its prescribed speed takes it "
                               f"(underside {surface - run.sinkage[-1]:.4f} m after twice the samples)")
    run.wall_time, run.sim_time = time.perf_counter() - t0, sim_time
    return run, init


def wheel_run(deme, gpu: int, raw: dict, bed: Path, slip: float, travel: float, sink_time: float,
              workdir: Path, speed: float = tm.WHEEL_SPEED, load: float = tm.WHEEL_LOAD,
              grain_rolling: float | None = None):
    """The wheel driven as terramechanics.drive_wheel does; (WheelRun, Initialize seconds)."""
    _, item = tm.collider_entry(raw, tm.WHEEL, "cylinder")
    radius, width = float(item["shape"]["cylinder"]["radius"]), float(item["shape"]["cylinder"]["length"])
    x0, y0 = float(item["position"][0]), float(item["position"][1])
    positions, radii = tm.bed_grains(bed)
    surface_at = tm.track_surface(positions, radii, x0 - radius, x0 + travel + radius,
                                  (y0 - width / 2, y0 + width / 2))
    dt = float(raw["world"]["dt"])
    g = abs(float(raw["world"].get("gravity", [0.0, 0.0, -tm.G])[2]))
    mass = load / g  # its weight is the load
    spin = speed / ((1.0 - slip) * radius)
    sim, rigid = new_solver(deme, gpu, raw, positions, radii, dt, grain_rolling)
    mesh = write_obj(workdir / "wheel.obj", *cylinder_mesh(radius, width))
    wheel = sim.AddWavefrontMeshObject(str(mesh), rigid)
    i_axis = 0.5 * mass * radius ** 2
    i_side = mass * (3 * radius ** 2 + width ** 2) / 12
    wheel.SetMass(mass)
    wheel.SetMOI([i_side, i_axis, i_side])
    wheel.SetFamily(SINK_FAMILY)
    wheel.SetInitPos([x0, y0, surface_at(x0) + radius + 0.0005])
    # "none": that component is left to the physics (the height); dictate False: only the given ones are held
    sim.SetFamilyPrescribedLinVel(SINK_FAMILY, "0", "0", "none", False)
    sim.SetFamilyPrescribedAngVel(SINK_FAMILY, "0", "0", "0", False)
    sim.SetFamilyPrescribedLinVel(DRIVE_FAMILY, f"{speed:.9g}", "0", "none", False)
    sim.SetFamilyPrescribedAngVel(DRIVE_FAMILY, "0", f"{spin:.9g}", "0", False)
    tracker = sim.Track(wheel)
    init = initialize(sim)
    run = tm.WheelRun(slip, speed, spin, load)
    h = tm.CONTROL_STEPS * dt
    t0 = time.perf_counter()
    advance(sim, max(1, round(sink_time / h)) * tm.CONTROL_STEPS, dt)
    sim_time = max(1, round(sink_time / h)) * h
    run.sinkage_static = surface_at(x0) - (float(tracker.Pos()[2]) - radius)
    sim.ChangeFamily(SINK_FAMILY, DRIVE_FAMILY)
    reads = max(1, tm.CONTROL_STEPS // READ_STEPS)
    samples = []
    bound = 2 * math.ceil(travel / (speed * h)) + 10  # a wheel DEME does not drive would never arrive
    while float(tracker.Pos()[0]) < x0 + travel:
        bound -= 1
        if bound < 0:
            raise RuntimeError(f"slip {slip:g}: DEME's wheel is at x {float(tracker.Pos()[0]):.4f} m after twice "
                               f"the control periods its prescribed speed needs to reach {x0 + travel:.4f}")
        f, tq = np.zeros(3), 0.0
        for _ in range(reads):
            advance(sim, tm.CONTROL_STEPS // reads, dt)
            f += np.asarray(tracker.ContactAcc(), dtype=float) * mass
            tq += float(tracker.ContactAngAccLocal()[1]) * i_axis
        f, tq = f / reads, tq / reads
        sim_time += reads * (tm.CONTROL_STEPS // reads) * dt
        pos = tracker.Pos()
        x, sink = float(pos[0]), surface_at(float(pos[0])) - (float(pos[2]) - radius)
        run.trace.append((x, float(f[0]), -tq, sink))
        if x >= x0 + travel / 2:
            samples.append((float(f[0]), -tq, sink, float(f[2])))
    run.wall_time, run.sim_time = time.perf_counter() - t0, sim_time
    dp, torque, sk, fz = np.mean(np.array(samples), axis=0)
    run.drawbar_pull, run.torque, run.sinkage, run.vertical_force = float(dp), float(torque), float(sk), float(fz)
    return run, init


# ---- the report ---------------------------------------------------------------------------------

def with_rolling(raw: dict, crr: float | None) -> dict:
    """The scene's mapping with its material's mu_r (DEME's Crr) replaced; None: as it is."""
    if crr is not None:
        raw["material"]["rolling_friction"] = float(crr)
    return raw


def card_name(gpu: int) -> str:
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader", "-i", str(gpu)],
                             capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        out = ""
    return out or f"cuda:{gpu}"


def card_tag(card: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "_", card)  # the card's name, as a file name


def keep_jit_cache() -> None:
    """DEME's Initialize JIT-compiles its kernels: this file keeps them between runs (and rows)."""
    os.environ.setdefault("DEME_PERSISTENT_JITIFY_CACHE", str(Path(tempfile.gettempdir()) / "deme_jitify.cache"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.peers.deme_terramechanics", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bed", type=Path, default=tm.BED_FILE,
                    help="the saved bed (impetus-sim --settle --save, or terramechanics --scale's); "
                         "default the shipped config/beds/sand_bed.npz")
    ap.add_argument("--scale", type=float, default=1.0, help="the bed's --scale: dt is the scene's times this")
    ap.add_argument("--gpu", type=int, default=0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=("plate", "wheel"))
    ap.add_argument("--slips", type=float, nargs="+", default=None)
    ap.add_argument("--grain-rolling", type=float, default=None, metavar="CRR",
                    help="Crr between two grains instead of the material's (walls and tools keep it); "
                         "the files get a _grainrolling<CRR> suffix")
    ap.add_argument("--rolling", type=float, default=None, metavar="CRR",
                    help="Crr of the material instead of the scene's mu_r: every contact's, walls and tools "
                         "too (with --grain-rolling, all but two grains'); the files get a _rolling<CRR> suffix")
    ap.add_argument("--out", type=Path, default=tm.RESULTS)
    args = ap.parse_args(argv)
    if args.rolling is not None and not 0.0 <= args.rolling <= 1.0:
        ap.error(f"--rolling: a coefficient in [0, 1], got {args.rolling:g}")
    if args.grain_rolling is not None and not 0.0 <= args.grain_rolling <= 1.0:
        ap.error(f"--grain-rolling: a coefficient in [0, 1], got {args.grain_rolling:g}")
    if not args.bed.is_file():
        ap.error(f"--bed: no such file: {args.bed}")
    slips = tuple(args.slips) if args.slips else ((0.2, 0.6) if args.quick else tm.SLIPS)
    try:
        import deme
    except ImportError as exc:
        print(f"deme_terramechanics: cannot import deme ({exc}); pip install \"deme[cuda12]\"", file=sys.stderr)
        return 2
    version = getattr(deme, "__version__", "?")
    positions, radii = tm.bed_grains(args.bed)
    card = card_name(args.gpu)
    workdir = Path(tempfile.mkdtemp(prefix="deme_terra_"))
    print(f"DEME {version} on {card}: bed {args.bed} ({len(radii):,} grains), meshes in {workdir}", flush=True)
    inits = []
    plates = bekker = wheels = None
    dt = None
    if args.only != "wheel":
        raw = with_rolling(tm.scaled(tm.read_scene(tm.PLATE_SCENE), args.scale, args.bed), args.rolling)
        dt = float(raw["world"]["dt"])
        plates = []
        for name in tm.PLATES:
            run, init = plate_run(deme, args.gpu, raw, args.bed, name, 0.05 if args.quick else tm.PLATE_SPEED,
                                  0.01 if args.quick else tm.PLATE_DEPTH, workdir, args.grain_rolling)
            plates.append(run)
            inits.append(init)
            n, k, r2 = tm.fit_power(run.sinkage, run.pressure)
            print(f"  {name}: Initialize {init:.1f} s; {len(run.sinkage)} samples to {max(run.sinkage) * 1e3:.1f} mm, "
                  f"max p {max(run.pressure) / 1e3:.3g} kPa, n {n:.3f} (R² {r2:.3f}), RTF {run.rtf:.3g}", flush=True)
        bekker = tm.fit_bekker(plates)
    if args.only != "plate":
        raw = with_rolling(tm.scaled(tm.read_scene(tm.WHEEL_SCENE), args.scale, args.bed), args.rolling)
        dt = float(raw["world"]["dt"])
        wheels = []
        for s in slips:
            run, init = wheel_run(deme, args.gpu, raw, args.bed, s, 0.05 if args.quick else tm.WHEEL_TRAVEL,
                                  0.1 if args.quick else tm.SINK_TIME, workdir, grain_rolling=args.grain_rolling)
            wheels.append(run)
            inits.append(init)
            print(f"  slip {s:g}: Initialize {init:.1f} s; DP {run.drawbar_pull:.3g} N, torque {run.torque:.3g} N m, "
                  f"sinkage {run.sinkage * 1e3:.2f} mm, F_z {run.vertical_force:.3g} N, RTF {run.rtf:.3g}", flush=True)
    command = ("python -m impetus_ros.bench.peers.deme_terramechanics" + (" --quick" if args.quick else "")
               + (f" --only {args.only}" if args.only else "")
               + (f" --scale {args.scale:g} --bed {args.bed.name}" if args.scale != 1 else "")
               + (f" --grain-rolling {args.grain_rolling:g}" if args.grain_rolling is not None else "")
               + (f" --rolling {args.rolling:g}" if args.rolling is not None else ""))
    text = tm.report(f"{card}, DEME {version}", command, args.scale, len(radii), dt, 1, plates, bekker, wheels,
                     speed=0.05 if args.quick else tm.PLATE_SPEED)
    text = text.replace("float32; scenes", "DEME's own precision; scenes", 1)
    text += (f"\nDEME Initialize (JIT) per run: {', '.join(f'{t:.1f}' for t in inits)} s, not in the RTF. "
             "This run's scenes are ours rebuilt in DEME (bench/peers/deme_terramechanics.py's docstring "
             "lists what is the same and what differs).\n")
    stem = tm.file_stem(f"terramechanics_deme_{card_tag(card)}", args.scale, args.quick)
    if args.grain_rolling is not None:
        stem += f"_grainrolling{args.grain_rolling:g}"
        text += f"Crr between two grains: {args.grain_rolling:g} (walls, plates and the wheel: the material's).\n"
    if args.rolling is not None:
        stem += f"_rolling{args.rolling:g}"
        text += f"Crr of the material: {args.rolling:g} (the scene's mu_r replaced).\n"
    tm.write_files(args.out, stem, text, {"code": f"DEME {version}", "card": card, "scale": args.scale,
                                          "grains": len(radii), "dt": dt, "initialize_s": inits,
                                          "grain_rolling": args.grain_rolling, "rolling": args.rolling},
                   plates, bekker, wheels)
    print(text)
    print(f"wrote {args.out / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    keep_jit_cache()
    sys.exit(main())
