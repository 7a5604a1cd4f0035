"""Sphere-steps per second of one bed of grains, resting and stirred, in our engine and in Chrono
DEM-Engine (DEME 3.0.19) on the same GPU, with the sanity figures that show whether both ran the
same physics:

    python -m impetus_ros.bench.peers.bed_rate --engine ours|deme --sizes 10000 100000 1000000
        --cases resting stirred [--dt 2e-5] [--steps 2048] [--settle 0.02] [--device cuda:0]
        [--gpu 0] [--max-registers R] [--block-dim B] --out DIR
    python -m impetus_ros.bench.peers.bed_rate --compare DIR

A bed at rest: `--engine settle --sizes ... --out BEDS` has our World settle each lattice until
it is at rest (kinetic energy below REST_KE a grain; --settle s at most, else it refuses and saves
nothing) and saves the grains; `--beds BEDS` then starts both engines' timed runs from
those same positions (no settle of their own unless --settle is given). Without --beds each
engine settles the lattice itself for --settle s (default 0.02: not at rest, see below).

Each engine writes DIR/bed_rate_<engine>_<card>.json and prints one line per row; --compare reads
every bed_rate_*.json in DIR (all from one card, or it refuses) and writes DIR/bed_rate_<card>.md:
ours beside DEME, row by row (a later file's row replaces an earlier one's).

The DEME side was written from the deme wheel's own pybind signatures and headers
(include/DEM/API.h) and its kernel sources (share/DEME/kernel), and ran on an NVIDIA H200 beside
ours (results/bed_rate_NVIDIA_H200.md; installed as peers/offline/README.md says). A 20-layer bed
comes to rest in about 0.3 s, the 1M one (170 R deep) in over a second.

The bed (`bed`, numpy only but for throughput.lattice: both sides build from it):
  - grains: throughput.lattice(n, R), R = 5 mm (a cubic lattice of spacing 2R, 0.1R jitter, the
    bottom layer touching z = 0), of config/plate_sinkage.yaml's sand (hertz_mindlin, E 1e7 Pa,
    nu 0.3, e 0.5, mu 0.5, mu_r 0.05, 2600 kg/m^3; mass from the density);
  - the box: the floor z = 0 and four walls WALL_MARGIN R outside the lattice's x/y extent, top
    open; gravity -9.81 z; one fixed step dt for both;
  - the protocol: settle (--settle s, untimed, from the lattice), then WARM_STEPS untimed steps,
    then --steps timed steps in chunks of CHUNK, each chunk synchronised and its wall time summed;
  - `stirred` adds a sphere of radius 10 R, parked during the settle PARK_CLEARANCE R above the
    lattice, near the -x wall and centred in y. When the warm-up begins it drops straight down to
    where it clears that engine's settled bed by STIRRER_GAP R (`Bed.stirrer_start`: the settle
    lifts the lattice's top by about a radius, so a start fixed in advance would leave it inside
    the bed or above it), and from there moves at (1.0, 0, -0.25) m/s without turning, digging in
    and ploughing along x through the warm-up and the timed steps (the default 2304 steps: 4.6 cm
    along x, 1.2 cm down).
A settle of 0.02 s does not bring the lattice to rest: it is releasing its initial overlaps and
starting to collapse (ours, 9,680 grains, KE per grain: 5e-6 J at 0.02 s, a peak of 3e-5 J near
0.09 s, 1e-8 J by 0.3 s; contacts per grain 2.2, then 4.7; a third of its grains move more than R
in the default timed steps). The sanity columns show how far each engine's bed is from rest;
--engine settle's beds (--beds) time a bed at rest.
Figures per row: sphere-steps/s = N x steps / wall; the real-time factor = steps x dt / wall;
setup seconds apart (ours: the World's build; DEME: Initialize, its JIT compile, kept in
DEME_PERSISTENT_JITIFY_CACHE's file between runs). Sanity after the timed steps: contacts per
grain counted as ours counts them (a grain pair from both grains, a wall or the stirrer once), the
lowest grain centre / R (on the floor: about 1), kinetic energy per grain (translation and
rotation, both), the grains that moved more than R since the warm-up began, the highest grain top
under the stirrer's start / R (the bed's surface), the stirrer's start and its final x beside
v_x x its moving time, and device memory per grain.

What is the same: the grains, their material and positions, the box, gravity, dt, the settle, the
stirrer's x and y, its height over the settled bed, speed and path, the number of steps, the
chunks and how they are timed.
What differs, and is each engine's own:
  - walls and the stirrer: ours are rigid (planes and a kinematic sphere collider; E* = E/(1 - nu^2));
    DEME's are its box domain's "top_open" planes and one sphere clump of its own template, of
    RIGID_E = 1000 x the grains' E (so E* matches) and the grains' nu, e, mu, mu_r; the stirrer's
    family is fixed during the settle, then the tracker sets its start and its family is changed
    to one dictated (SetFamilyPrescribedLinVel / AngVel); its mass is a sand sphere's (m* of a
    grain with it: 0.999 m_grain, as on a rigid body);
  - the contact law (deme_terramechanics.py's docstring: rolling resistance, damping); ours never
    steps below its stable substep count (the row's `substeps`: more than 1 means ours ran that many
    substeps per dt) and releases the lattice's initial overlaps (up to 0.1 R) at no more than
    world.max_separation_speed (the sand scene's 1 m/s); DEME releases them at whatever speed
    their spring energy gives;
  - DEME steps for `for (t = 0; t < duration; t += h)` with h in float32: DoDynamicsThenSync of
    chunk x dt makes chunk + 1 steps (seen on its host code), so each call asks for (chunk - 1/2) h
    and the row gives the steps DEME's own clock (GetSimTime) counted;
  - each DEME row runs in a process of its own that ends without DEME's destructor (on the stand-in
    runtime it freed a pinned buffer twice and wrote into a freed one): a row that fails costs
    only itself, and the next starts on an empty GPU;
  - sanity sources: ours World.stats() (contacts, kinetic energy) and positions(); DEME: the pairs
    with a force (GetContactDetailedInfo) for the contact count and its potential pairs
    (GetNumContacts: those within its margin too) apart, its clump_kinetic_energy inspector
    (translation + rotation, as its INSP_CODE_CLUMP_KE) less the stirrer's own, a tracker's
    positions of the grains (clump_min_z would give the lowest sphere bottom, the stirrer's
    included), and its own device-memory accounting (dT + kT) where ours reads Warp's memory pool
    (CPU: the World's arrays).
The DEME branch imports Warp (for throughput.lattice, nothing more: no Warp device starts).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import terramechanics as tm
from .deme_terramechanics import RIGID_E, card_name, card_tag, deme_duration, initialize, keep_jit_cache, material_of

RADIUS = 0.005  # m, every grain
DT, STEPS, SETTLE = 2e-5, 2048, 0.02  # s, timed steps, s
# --engine settle: at rest below this kinetic energy a grain (a mean speed of ~4 mm/s), checked
# every REST_CHECK s, for at most SETTLE_MAX s unless --settle says otherwise
REST_KE, REST_CHECK, SETTLE_MAX = 1.0e-8, 0.02, 3.0  # J, s, s
MAX_SETTLE_STEPS = 1e9  # a settle longer than this is a typo
CHUNK = 64  # steps per timed call (ours: one recorded graph; DEME: one DoDynamicsThenSync)
# Untimed steps once the stirrer moves: ours runs a new variant's first chunks plainly and records
# its graph on the third (Stepper._replay), so the timed chunks are all replays, as in a long run.
WARM_STEPS = 4 * CHUNK
CASES = ("resting", "stirred")
WALL_MARGIN = 0.25  # R between the lattice's outermost grain surface and a wall
STIRRER_RADII = 10.0  # the stirrer's radius over R
STIRRER_GAP = 0.25  # R between the stirrer and the nearest grain of the settled bed when it starts
# R from the lattice's top to the parked stirrer's bottom: the settle lifts the top (its released
# overlaps; ours: 1 R in 0.02 s at 11 layers, 1.1 R at 20), and the bed must not reach it
PARK_CLEARANCE = 5.0
STIRRER_INSET = 1.0  # R from the -x wall to the stirrer's surface
STIRRER_VELOCITY = (1.0, 0.0, -0.25)  # m/s from the warm-up on
DOMAIN_HEADROOM = 20.0  # R of DEME's domain above the highest thing in it
GRAINS_FAMILY, PARKED_FAMILY, MOVING_FAMILY = 0, 1, 2  # DEME family numbers
CONFIRMED_FORCE = 1e-15  # N: a DEME pair with a force (or torque) at least this is a contact
ROW_FIELDS = ("n", "case", "dt", "steps", "settle_steps", "warm_steps", "steps_done", "substeps_min",
              "substeps_max", "setup_s", "wall_s", "sphere_steps_per_s", "rtf", "contacts_per_grain",
              "potential_pairs_per_grain", "lowest_centre_over_r", "kinetic_energy_per_grain",
              "grains_moved_over_r", "top_over_r", "stirrer_x_start", "stirrer_z_start", "stirrer_x_final",
              "stirrer_x_expected", "bytes_per_grain", "list_rebuilds")


# ---- the bed both engines build -----------------------------------------------------------------

@dataclass(frozen=True)
class Stirrer:
    radius: float
    park: tuple  # its centre during the settle; it starts from stirrer_start's
    velocity: tuple
    mass: float


@dataclass(frozen=True)
class Bed:
    case: str
    positions: np.ndarray  # (N, 3) grain centres at the start of the settle
    radius: float
    material: dict  # the scene file's material mapping (our keys)
    max_separation_speed: float
    box: tuple  # ((x0, x1), (y0, y1), (z0, z1)): walls, floor and DEME's domain top
    gravity: tuple
    dt: float
    settle_steps: int
    warm_steps: int
    steps: int
    stirrer: Stirrer | None

    @property
    def count(self) -> int:
        return len(self.positions)

    @property
    def grain_mass(self) -> float:
        return sphere_mass(self.material["density"], self.radius)

    @property
    def moving_time(self) -> float:
        """Seconds the stirrer moves: the warm-up and the timed steps."""
        return (self.warm_steps + self.steps) * self.dt

    def stirrer_x_expected(self) -> float | None:
        s = self.stirrer
        return None if s is None else s.park[0] + s.velocity[0] * self.moving_time

    def axis(self) -> tuple:
        """(x, y) of the stirrer's centre at its start (a resting bed: where it would start)."""
        (x0, _), (y0, y1), _ = self.box
        return x0 + (STIRRER_RADII + STIRRER_INSET) * self.radius, 0.5 * (y0 + y1)

    def top_under_stirrer(self, positions: np.ndarray) -> float:
        """The highest grain top under the stirrer's start (its radius around axis()): the bed's surface."""
        p = np.asarray(positions, dtype=np.float64)
        under = np.hypot(p[:, 0] - self.axis()[0], p[:, 1] - self.axis()[1]) < STIRRER_RADII * self.radius
        return float(p[under, 2].max() if under.any() else p[:, 2].max()) + self.radius

    def stirrer_start(self, positions: np.ndarray) -> tuple:
        """Where the stirrer starts moving: straight below its park, the lowest height at which
        it clears every grain by STIRRER_GAP R (just above the settled bed)."""
        p = np.asarray(positions, dtype=np.float64)
        x, y = self.axis()
        reach = self.stirrer.radius + self.radius * (1.0 + STIRRER_GAP)  # centre to centre at the gap
        d = np.hypot(p[:, 0] - x, p[:, 1] - y)
        near = d < reach
        clear = p[near, 2] + np.sqrt(reach * reach - d[near] ** 2) if near.any() else [reach]
        return (x, y, float(np.max(clear)))


def sphere_mass(density: float, radius: float) -> float:
    return density * 4.0 / 3.0 * math.pi * radius ** 3


def bed(n: int, case: str, dt: float = DT, steps: int = STEPS, settle: float = SETTLE,
        warm_steps: int = WARM_STEPS, start: np.ndarray | None = None) -> Bed:
    """The bed of about ``n`` grains for ``case`` (module docstring); its grains at ``start``
    (a settled bed of this lattice, bed_file) or on the lattice. The box and the stirrer's park
    are the lattice's either way."""
    from ..throughput import lattice  # Warp is imported with it, not started

    if case not in CASES:
        raise ValueError(f"case: one of {', '.join(CASES)}, got {case!r}")
    raw = tm.read_scene(tm.PLATE_SCENE)  # the sand: its material and release speed
    r = RADIUS
    points = lattice(n, r)
    grains = points if start is None else np.asarray(start, dtype=np.float64)
    if grains.shape != points.shape:
        raise ValueError(f"a settled bed of {len(grains)} grains for a lattice of {len(points)}")
    lo = points.min(axis=0) - r * (1.0 + WALL_MARGIN)
    hi = points.max(axis=0) + r * (1.0 + WALL_MARGIN)
    top = float(points[:, 2].max()) + r
    stirrer = None
    if case == "stirred":
        rs = STIRRER_RADII * r
        x = float(lo[0]) + rs + STIRRER_INSET * r  # = Bed.axis()
        park = (x, 0.5 * float(lo[1] + hi[1]), top + PARK_CLEARANCE * r + rs)
        stirrer = Stirrer(rs, park, STIRRER_VELOCITY, sphere_mass(float(raw["material"]["density"]), rs))
        top = park[2] + rs
    box = ((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1])), (0.0, top + DOMAIN_HEADROOM * r))
    return Bed(case=case, positions=grains, radius=r, material=dict(raw["material"]),
               max_separation_speed=float(raw["world"]["max_separation_speed"]), box=box,
               gravity=(0.0, 0.0, -tm.G), dt=float(dt), settle_steps=max(0, round(settle / dt)),
               warm_steps=int(warm_steps), steps=int(steps), stirrer=stirrer)


def bed_file(folder: Path, n: int) -> Path:
    return Path(folder) / f"bed_rate_bed_{n}.npz"


class BedError(ValueError):
    """A saved bed that is no start for a resting row: it was saved still moving."""


def checked_bed(folder: Path, n: int) -> Path:
    """The file of the ``n``-grain lattice's settled bed in ``folder``, its grains not read:
    FileNotFoundError where there is none; BedError for one saved still moving (KE past REST_KE)."""
    path = bed_file(folder, n)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no settled bed of {n} grains (make it with --engine settle)")
    with np.load(path, allow_pickle=False) as data:
        ke = float(data["kinetic_energy_per_grain"]) if "kinetic_energy_per_grain" in data.files else 0.0
    if not ke < REST_KE:
        raise BedError(f"{path}: saved still moving (kinetic energy {ke:.3g} J a grain, rest is below "
                       f"{REST_KE:g}); settle it again with --engine settle")
    return path


def load_start(folder: Path | None, n: int) -> np.ndarray | None:
    """The settled grains of the ``n``-grain lattice in ``folder`` (None: no folder; the lattice),
    refused as checked_bed says."""
    if folder is None:
        return None
    with np.load(checked_bed(folder, n), allow_pickle=False) as data:
        return np.asarray(data["positions"], dtype=np.float64)


def make_row(**fields) -> dict:
    """A row of the json: exactly ROW_FIELDS (both engines' rows go through here)."""
    if set(fields) != set(ROW_FIELDS):
        raise KeyError(f"row fields: missing {sorted(set(ROW_FIELDS) - set(fields))}, "
                       f"unknown {sorted(set(fields) - set(ROW_FIELDS))}")
    return {k: fields[k] for k in ROW_FIELDS}


def rates(b: Bed, wall: float) -> dict:
    return {"wall_s": wall, "sphere_steps_per_s": b.count * b.steps / wall, "rtf": b.steps * b.dt / wall}


def moved_over_r(before: np.ndarray, after: np.ndarray, radius: float) -> int:
    return int((np.linalg.norm(np.asarray(after, float) - np.asarray(before, float), axis=1) > radius).sum())


# ---- ours ---------------------------------------------------------------------------------------

def planes(b: Bed) -> list[dict]:
    """The floor and four walls as our planes n.x + offset = 0, solid on the negative side."""
    (x0, x1), (y0, y1), (z0, _) = b.box
    return [{"normal": [0, 0, 1], "offset": -z0},
            {"normal": [1, 0, 0], "offset": -x0}, {"normal": [-1, 0, 0], "offset": x1},
            {"normal": [0, 1, 0], "offset": -y0}, {"normal": [0, -1, 0], "offset": y1}]


def ours_scene(b: Bed, device: str, more_colliders: tuple = ()):
    """The bed as our scene; ``more_colliders``: scene entries of colliders besides the stirrer
    (bench/collider_placement.py parks some over the bed)."""
    from impetus_ros.physics import load_scene

    scene = {"world": {"dt": b.dt, "solver": "dem", "neighbours": "verlet_list", "device": device,
                       "gravity": list(b.gravity), "max_separation_speed": b.max_separation_speed},
             "material": dict(b.material), "planes": planes(b), "particles": []}
    colliders = list(more_colliders)
    if b.stirrer is not None:  # rigid: no material of its own
        colliders.insert(0, {"name": "stirrer", "shape": {"sphere": {"radius": b.stirrer.radius}},
                             "position": list(b.stirrer.park), "mode": "kinematic"})
    if colliders:
        scene["colliders"] = colliders
    return load_scene(scene).with_particles(b.positions, b.radius)


def step_chunks(world, steps: int, sync):
    for k in range(0, steps, CHUNK):
        world.step(min(CHUNK, steps - k))
    sync()


def run_ours(b: Bed, device: str, launch=None) -> dict:
    """Our row of bed ``b``; ``launch``: the World's LaunchSettings (None: its defaults)."""
    import warp as wp

    from impetus_ros.bench.commit_rate import arrays_bytes
    from impetus_ros.physics import World

    def sync():
        wp.synchronize_device(device)

    cuda = device != "cpu"
    pool = wp.get_mempool_used_mem_current(device) if cuda else 0
    t0 = time.perf_counter()
    w = World.from_scene(ours_scene(b, device), launch=launch)
    sync()
    setup = time.perf_counter() - t0
    held = wp.get_mempool_used_mem_current(device) - pool if cuda else 0
    step_chunks(w, b.settle_steps, sync)
    start = w.positions().astype(np.float64)
    stirrer = None if b.stirrer is None else b.stirrer_start(start)
    if stirrer is not None:  # a jump from its park, moving from now on
        w.set_collider_pose("stirrer", stirrer, velocity=b.stirrer.velocity, angular_velocity=(0, 0, 0))
    step_chunks(w, b.warm_steps, sync)
    built = w.stats()["neighbour_rebuilds"]
    wall, substeps = 0.0, []
    for _ in range(b.steps // CHUNK):
        t0 = time.perf_counter()
        w.step(CHUNK)
        sync()
        wall += time.perf_counter() - t0
        substeps.append(w.substeps)
    st = w.stats()
    end = w.positions().astype(np.float64)
    if not cuda:  # no pool: the arrays the World holds after its steps
        held = arrays_bytes(w)
    n = b.count
    return make_row(
        n=n, case=b.case, dt=b.dt, steps=b.steps, settle_steps=b.settle_steps, warm_steps=b.warm_steps,
        steps_done=st["steps"] - b.settle_steps - b.warm_steps, substeps_min=min(substeps), substeps_max=max(substeps),
        setup_s=setup, **rates(b, wall), contacts_per_grain=st["contacts"] / n, potential_pairs_per_grain=None,
        lowest_centre_over_r=float(end[:, 2].min()) / b.radius, kinetic_energy_per_grain=st["kinetic_energy"] / n,
        grains_moved_over_r=moved_over_r(start, end, b.radius), top_over_r=b.top_under_stirrer(start) / b.radius,
        stirrer_x_start=None if stirrer is None else stirrer[0],
        stirrer_z_start=None if stirrer is None else stirrer[2],
        stirrer_x_final=None if stirrer is None else float(w.collider_pose("stirrer")[0][0]),
        stirrer_x_expected=b.stirrer_x_expected(), bytes_per_grain=held / n,
        list_rebuilds=st["neighbour_rebuilds"] - built)


class NotAtRest(Exception):
    """--engine settle: the bed still moved after the most time it was given."""


def settle_ours(n: int, most: float, dt: float, device: str, folder: Path) -> str:
    """Our World steps the ``n``-grain lattice (the resting case's box, no stirrer) until it is
    at rest (REST_KE), at most ``most`` s, and saves its grains' positions: the start both
    engines' timed runs share. NotAtRest, and no file, if it still moves then."""
    import warp as wp

    from impetus_ros.physics import World

    bed_file(folder, n).unlink(missing_ok=True)  # a refusal must not leave an older bed to start from
    b = bed(n, "resting", dt, CHUNK, 0.0)
    w = World.from_scene(ours_scene(b, device))
    check, limit = max(1, round(REST_CHECK / dt)), math.floor(most / dt * (1.0 + 1e-12))  # never past ``most``
    t0, done = time.perf_counter(), 0
    while True:
        steps = min(check, limit - done)
        step_chunks(w, steps, lambda: wp.synchronize_device(device))
        done += steps
        st = w.stats()
        ke = st["kinetic_energy"] / b.count
        if ke < REST_KE or done >= limit:
            break
    if not ke < REST_KE:
        raise NotAtRest(f"N={b.count}: not at rest after {done * dt:g} s (kinetic energy {ke:.3g} J a grain, "
                        f"rest is below {REST_KE:g}); give it longer with --settle S")
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(bed_file(folder, n), positions=w.positions().astype(np.float64), settle_s=done * dt, dt=dt,
             kinetic_energy_per_grain=ke, contacts_per_grain=st["contacts"] / b.count)
    return (f"settled N={b.count}: at rest after {done} steps of {dt:g} s ({done * dt:g} s) in "
            f"{time.perf_counter() - t0:.1f} s; KE/grain {ke:.3g} J, contacts/grain {st['contacts'] / b.count:.2f}, "
            f"lowest centre {float(w.positions()[:, 2].min()) / b.radius:.3f} R -> {bed_file(folder, n)}")


# ---- DEME ---------------------------------------------------------------------------------------

def deme_solver(deme, gpu: int, b: Bed):
    """DEME holding the bed (deme_terramechanics.new_solver's pattern, this box): (solver, grain
    batch, stirrer batch or None)."""
    mat = material_of({"material": b.material})
    sim = deme.DEMSolver([gpu])
    sim.SetVerbosity("ERROR")
    grains = sim.LoadMaterial({k: mat[k] for k in ("E", "nu", "CoR", "mu", "Crr")})
    rigid = sim.LoadMaterial({"E": RIGID_E * mat["E"], "nu": mat["nu"], "CoR": mat["CoR"], "mu": mat["mu"],
                              "Crr": mat["Crr"]})
    sim.InstructBoxDomainDimension(*b.box)
    sim.InstructBoxDomainBoundingBC("top_open", rigid)
    grain = sim.LoadSphereType(b.grain_mass, b.radius, grains)
    batch = sim.AddClumps(grain, b.positions.tolist())
    batch.SetFamily(GRAINS_FAMILY)
    stirrer = None
    if b.stirrer is not None:
        s = b.stirrer
        stirrer = sim.AddClumps(sim.LoadSphereType(s.mass, s.radius, rigid), [list(s.park)])
        stirrer.SetFamily(PARKED_FAMILY)
        sim.SetFamilyFixed(PARKED_FAMILY)
        sim.SetFamilyPrescribedLinVel(MOVING_FAMILY, *(f"{v:.9g}" for v in s.velocity))
        sim.SetFamilyPrescribedAngVel(MOVING_FAMILY, "0", "0", "0")
    sim.SetGravitationalAcceleration(list(b.gravity))
    sim.SetInitTimeStep(b.dt)
    sim.SetMaxVelocity(5.0)
    sim.SetErrorOutVelocity(100.0)
    return sim, batch, stirrer


def deme_contacts(sim, stirrer_id: int | None) -> int:
    """Contacts as ours counts them: of the pairs with a force, a grain pair twice (once for each
    grain), a grain on a wall or on the stirrer once."""
    info = sim.GetContactDetailedInfo(CONFIRMED_FORCE)
    grain_pair = np.asarray(info.GetContactType(), dtype=str) == "SS"
    if stirrer_id is not None:
        grain_pair &= (np.asarray(info.GetAOwner()) != stirrer_id) & (np.asarray(info.GetBOwner()) != stirrer_id)
    return int(2 * grain_pair.sum() + (~grain_pair).sum())


def stirrer_energy(tracker) -> float:
    """The stirrer's own kinetic energy (DEME's clump inspector sums it with the grains')."""
    v, w = np.asarray(tracker.Vel(), float), np.asarray(tracker.AngVelLocal(), float)
    return 0.5 * float(tracker.Mass()) * float(v @ v) + 0.5 * float(np.asarray(tracker.MOI(), float) @ (w * w))


def run_deme(deme, gpu: int, b: Bed) -> tuple[dict, object]:
    """The row and the solver: the caller decides when DEME's destructor runs (deme_child)."""
    sim, batch, stirrer = deme_solver(deme, gpu, b)
    grains = sim.Track(batch)
    stirring = sim.Track(stirrer) if stirrer is not None else None
    energy = sim.CreateInspector("clump_kinetic_energy")  # before Initialize: it is compiled with it
    setup = initialize(sim)
    if b.settle_steps:
        sim.DoDynamicsThenSync(deme_duration(b.settle_steps, b.dt))
    start = np.asarray(grains.Positions(), float)
    where = None if stirring is None else b.stirrer_start(start)
    if where is not None:  # a jump from its park, moving from now on
        stirring.SetPos(list(where))
        sim.ChangeFamily(PARKED_FAMILY, MOVING_FAMILY)
    for k in range(0, b.warm_steps, CHUNK):
        sim.DoDynamicsThenSync(deme_duration(min(CHUNK, b.warm_steps - k), b.dt))
    clock = sim.GetSimTime()
    wall = 0.0
    for _ in range(b.steps // CHUNK):
        t0 = time.perf_counter()
        sim.DoDynamicsThenSync(deme_duration(CHUNK, b.dt))
        wall += time.perf_counter() - t0
    done = round((sim.GetSimTime() - clock) / float(np.float32(b.dt)))
    end = np.asarray(grains.Positions(), float)
    n = b.count
    ke = float(energy.GetValue()) - (stirrer_energy(stirring) if stirring is not None else 0.0)
    row = make_row(
        n=n, case=b.case, dt=b.dt, steps=b.steps, settle_steps=b.settle_steps, warm_steps=b.warm_steps,
        steps_done=done, substeps_min=1, substeps_max=1, setup_s=setup, **rates(b, wall),
        contacts_per_grain=deme_contacts(sim, stirring.GetOwnerID() if stirring is not None else None) / n,
        potential_pairs_per_grain=sim.GetNumContacts() / n,
        lowest_centre_over_r=float(end[:, 2].min()) / b.radius if len(end) else None,
        kinetic_energy_per_grain=ke / n, grains_moved_over_r=moved_over_r(start, end, b.radius),
        top_over_r=b.top_under_stirrer(start) / b.radius,
        stirrer_x_start=None if where is None else where[0], stirrer_z_start=None if where is None else where[2],
        stirrer_x_final=None if stirring is None else float(stirring.Pos()[0]),
        stirrer_x_expected=b.stirrer_x_expected(),
        bytes_per_grain=(sim.GetDeviceMemUsageDynamic() + sim.GetDeviceMemUsageKinematic()) / n,
        list_rebuilds=None)  # DEME's contact detection runs on its own cadence
    return row, sim


# ---- files --------------------------------------------------------------------------------------

def fmt(x, spec: str = ".3g") -> str:
    return "—" if x is None else format(x, spec)


def row_line(engine: str, r: dict) -> str:
    subs = (f"{r['substeps_min']}" if r["substeps_min"] == r["substeps_max"]
            else f"{r['substeps_min']}-{r['substeps_max']}")
    more = f" (ours ran {subs} substeps per dt)" if r["substeps_max"] > 1 else ""
    stir = "" if r["stirrer_x_final"] is None else (
        f", stirrer from z {r['stirrer_z_start'] / RADIUS:.2f} R, x {r['stirrer_x_start']:.4f} -> "
        f"{r['stirrer_x_final']:.4f} m (v t: {r['stirrer_x_expected']:.4f})")
    return (f"{engine} N={r['n']} {r['case']}: {r['sphere_steps_per_s']:.3e} sphere-steps/s, RTF {r['rtf']:.3g}, "
            f"{r['steps_done']} steps of {r['dt']:g} s{more}; contacts/grain {r['contacts_per_grain']:.2f}, "
            f"lowest centre {fmt(r['lowest_centre_over_r'], '.3f')} R, KE/grain "
            f"{r['kinetic_energy_per_grain']:.3g} J, moved > R {r['grains_moved_over_r']}, "
            f"top {r['top_over_r']:.2f} R{stir}, "
            f"{r['bytes_per_grain']:.0f} B/grain, setup {r['setup_s']:.1f} s"
            + ("" if r.get("list_rebuilds") is None else f", list rebuilt {r['list_rebuilds']} times"))


DEFAULT_LAUNCH = {"max_registers": "auto", "block_dim": None}


def launch_tag(launch: dict | None) -> str:
    """The file name's mark of ours' launch flags ('' for the World's own), so a sweep's runs
    each keep a file."""
    given = {**DEFAULT_LAUNCH, **(launch or {})}
    parts = ([f"regs{given['max_registers'] or 'none'}"] if given["max_registers"] != "auto" else []) + (
        [f"block{given['block_dim']}"] if given["block_dim"] is not None else [])
    return "".join(f"_{p}" for p in parts)


def write_rows(out: Path, meta: dict, rows: list[dict]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"bed_rate_{meta['engine']}_{card_tag(meta['card'])}{launch_tag(meta.get('launch'))}.json"
    path.write_text(json.dumps({**meta, "rows": rows}, indent=1))
    return path


# ---- the comparison -----------------------------------------------------------------------------

class CompareError(Exception):
    pass


def read_results(folder: Path) -> tuple[str, dict]:
    """(card, {engine: {(n, case, dt): row}}) from every bed_rate_*.json in ``folder``; a later
    file's row (its "date") replaces an earlier one's. CompareError when there are none or they
    come from more than one card."""
    files = sorted(Path(folder).glob("bed_rate_*.json"))
    if not files:
        raise CompareError(f"no bed_rate_*.json in {folder}")
    docs = []
    for f in files:
        try:
            docs.append(json.loads(f.read_text()) | {"file": f.name})
        except (json.JSONDecodeError, TypeError, UnicodeDecodeError) as exc:
            raise CompareError(f"{f}: not a bed_rate result ({exc})") from None
    docs.sort(key=lambda d: d.get("date", ""))
    launches = {launch_tag(d.get("launch")) for d in docs if d.get("engine") == "ours"}
    if len(launches) > 1:
        raise CompareError("ours files of more than one launch setting (a sweep): "
                           + "; ".join(f"{d['file']}: {d.get('code', '?')}" for d in docs if d.get("engine") == "ours")
                           + "; compare one setting at a time")
    cards = {card_tag(d["card"]): d["card"] for d in docs}
    if len(cards) > 1:
        raise CompareError("refusing to compare rows from different cards: "
                           + "; ".join(f"{d['file']}: {d['card']}" for d in docs))
    table: dict = {}
    for d in docs:
        for r in d["rows"]:
            table.setdefault(d["engine"], {})[(r["n"], r["case"], r["dt"])] = r | {"code": d.get("code", "")}
    return next(iter(cards.values())), table


def pair(a: dict | None, b: dict | None, key: str, spec: str = ".3g") -> str:
    return f"{fmt(None if a is None else a[key], spec)} / {fmt(None if b is None else b[key], spec)}"


def comparison(card: str, table: dict) -> str:
    ours, deme = table.get("ours", {}), table.get("deme", {})
    codes = sorted({r["code"] for side in (ours, deme) for r in side.values()})
    lines = [f"# One bed, ours and DEME, on {card}", "",
             f"Codes: {', '.join(codes)}. `python -m impetus_ros.bench.peers.bed_rate` (its docstring has the "
             "protocol). Sphere-steps/s = N x timed steps / their wall time (higher is better); RTF = simulated / "
             "wall seconds; ratio = ours / DEME. Pairs read ours / DEME.", "",
             "| N | case | dt s | ours sphere-steps/s | DEME sphere-steps/s | ours / DEME | RTF ours / DEME | "
             "ours substeps | contacts/grain | lowest centre / R | KE/grain J | moved > R | surface / R | "
             "stirrer start z / R | stirrer x m (v t) | B/grain | DEME potential pairs/grain | setup s | "
             "ours list rebuilds |",
             "|---:|---|---:|---:|---:|---:|---|---:|---|---|---|---|---|---|---|---|---:|---|---:|"]
    for key in sorted(set(ours) | set(deme), key=lambda k: (k[0], CASES.index(k[1]) if k[1] in CASES else 9, k[2])):
        a, b = ours.get(key), deme.get(key)
        ratio = a["sphere_steps_per_s"] / b["sphere_steps_per_s"] if a and b else None
        subs = "—" if a is None else (f"{a['substeps_min']}" if a["substeps_min"] == a["substeps_max"]
                                      else f"{a['substeps_min']}-{a['substeps_max']}")
        expected = (a or b)["stirrer_x_expected"]
        stir = "—" if expected is None else f"{pair(a, b, 'stirrer_x_final', '.4f')} ({expected:.4f})"
        start = "—" if expected is None else pair(*(None if r is None else {"z": r["stirrer_z_start"] / RADIUS}
                                                    for r in (a, b)), "z", ".2f")
        lines.append(
            f"| {key[0]} | {key[1]} | {key[2]:g} | {fmt(a and a['sphere_steps_per_s'], '.3e')} | "
            f"{fmt(b and b['sphere_steps_per_s'], '.3e')} | {fmt(ratio, '.2f')} | {pair(a, b, 'rtf')} | {subs} | "
            f"{pair(a, b, 'contacts_per_grain', '.2f')} | {pair(a, b, 'lowest_centre_over_r', '.3f')} | "
            f"{pair(a, b, 'kinetic_energy_per_grain')} | {pair(a, b, 'grains_moved_over_r', 'd')} | "
            f"{pair(a, b, 'top_over_r', '.2f')} | {start} | {stir} | "
            f"{pair(a, b, 'bytes_per_grain', '.0f')} | {fmt(b and b['potential_pairs_per_grain'], '.2f')} | "
            f"{pair(a, b, 'setup_s', '.1f')} | {fmt(a and a.get('list_rebuilds'), 'd')} |")
    lines += ["", COMPARISON_NOTE]
    return "\n".join(lines) + "\n"


COMPARISON_NOTE = (
    "The same in both: the grains (throughput.lattice, R = 5 mm, config/plate_sinkage.yaml's sand), the box, "
    "gravity, dt, the start (the json's `start`: the same settled grains, or each engine's own settle of the "
    "lattice), the stirrer (radius 10 R; its x, y and its gap over each engine's "
    "settled bed at the start; (1, 0, -0.25) m/s from the warm-up on, no spin) and the steps, in chunks of 64, each "
    "synchronised, their wall times summed. A short settle leaves the lattice far from rest (the KE and contacts "
    "columns; bed_rate.py's docstring). What differs: "
    "each engine's contact law (bed_rate.py and deme_terramechanics.py's docstrings); ours' walls and stirrer are "
    "rigid, DEME's have 1000 x the grains' E; ours never steps below its stable substeps (`ours substeps`) and "
    "releases the lattice's initial overlaps at 1 m/s at most, DEME at their spring's speed; contacts are counted "
    "as ours counts them (grain pairs twice, walls and the stirrer once; DEME: its pairs with a force, its potential "
    "pairs, margin included, apart); kinetic energy includes rotation in both (DEME's less its stirrer's); memory "
    "is Warp's pool (ours) and DEME's own dT + kT accounting. Setup: ours builds its World, DEME's Initialize "
    "JIT-compiles its kernels; neither is in the rates.")


def compare(folder: Path) -> Path:
    card, table = read_results(folder)
    path = Path(folder) / f"bed_rate_{card_tag(card)}.md"
    path.write_text(comparison(card, table))
    return path


# ---- the command --------------------------------------------------------------------------------

def parse(argv):
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.peers.bed_rate", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--engine", choices=("ours", "deme", "settle"),
                    help="settle: our World settles each size's lattice until it is at rest (at most "
                         "--settle s) and saves it to --out")
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    ap.add_argument("--dt", type=float, default=DT)
    ap.add_argument("--steps", type=int, default=STEPS, help=f"timed steps, a multiple of {CHUNK}")
    ap.add_argument("--settle", type=float, default=None,
                    help=f"untimed seconds from the start (default {SETTLE:g}; 0 with --beds); "
                         f"--engine settle: the most it settles for (default {SETTLE_MAX:g})")
    ap.add_argument("--beds", type=Path, default=None, metavar="DIR",
                    help="start from the settled beds --engine settle saved in DIR (both engines alike)")
    ap.add_argument("--device", default=None, help="ours: a Warp device (default cuda:0 if there is one)")
    ap.add_argument("--gpu", type=int, default=0, help="DEME: the CUDA device")
    ap.add_argument("--max-registers", type=int, default=None, metavar="R",
                    help="ours: the step kernel's register cap on CUDA (0: none; default: chosen per launch)")
    ap.add_argument("--block-dim", type=int, default=None, metavar="B",
                    help="ours: the step kernel's threads a block on CUDA (default: the World's)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--compare", type=Path, default=None, metavar="DIR")
    ap.add_argument("--row-to", type=Path, default=None, help=argparse.SUPPRESS)  # a DEME row's own process
    args = ap.parse_args(argv)
    if args.compare is None and (args.engine is None or (args.out is None and args.row_to is None)):
        ap.error("give --engine and --out, or --compare DIR")
    if args.steps <= 0 or args.steps % CHUNK:
        ap.error(f"--steps must be a positive multiple of {CHUNK}")
    if args.settle is None:
        args.settle = SETTLE_MAX if args.engine == "settle" else 0.0 if args.beds else SETTLE
    if any(n < 8 for n in args.sizes):
        ap.error("--sizes: each at least 8 grains (one lattice cell)")
    if args.beds is not None and not args.beds.is_dir():
        ap.error(f"--beds {args.beds}: no such directory (make the beds with --engine settle --out DIR)")
    if not (math.isfinite(args.dt) and math.isfinite(args.settle) and args.dt > 0 and args.settle >= 0):
        ap.error("--dt must be finite and positive, --settle finite and not negative")
    if args.engine != "ours" and (args.max_registers is not None or args.block_dim is not None):
        ap.error("--max-registers and --block-dim set ours' launch: they go with --engine ours")
    if args.max_registers is not None and not 0 <= args.max_registers <= 255:
        ap.error(f"--max-registers: 0 (no cap) to 255, got {args.max_registers}")
    if args.block_dim is not None and not (32 <= args.block_dim <= 1024 and args.block_dim % 32 == 0):
        ap.error(f"--block-dim: a multiple of 32 from 32 to 1024, got {args.block_dim}")
    if args.engine == "settle" and not args.settle >= args.dt:
        ap.error(f"--engine settle: --settle (the most it settles for) must be at least one step, {args.dt:g} s")
    if args.settle / args.dt > MAX_SETTLE_STEPS:
        ap.error(f"--settle / --dt: more than {MAX_SETTLE_STEPS:.0e} steps")
    return args


def launch_given(args) -> dict:
    """The LaunchSettings fields --max-registers and --block-dim give (0 registers: no cap)."""
    given = {}
    if args.max_registers is not None:
        given["max_registers"] = args.max_registers or None
    if args.block_dim is not None:
        given["block_dim"] = args.block_dim
    return given


def launch_settings(args):
    """Ours' LaunchSettings from --max-registers and --block-dim (None: the World's own)."""
    given = launch_given(args)
    if not given:
        return None
    from impetus_ros.physics.world import LaunchSettings

    return LaunchSettings(**given)


def ours_rows(args, device: str) -> list[dict]:
    rows = []
    for n in args.sizes:
        for case in args.cases:
            b = bed(n, case, args.dt, args.steps, args.settle, start=load_start(args.beds, n))
            rows.append(run_ours(b, device, launch_settings(args)))
            print(row_line("ours", rows[-1]), flush=True)
    return rows


def deme_rows(args) -> list[dict]:
    """Each row in a process of its own: a solver that fails (or whose end fails) costs its row
    only, and the next one starts on an empty GPU."""
    rows = []
    for n in args.sizes:
        for case in args.cases:
            with tempfile.TemporaryDirectory(prefix="bed_rate_") as tmp:
                out = Path(tmp) / "row.json"
                rc = subprocess.run([sys.executable, "-m", "impetus_ros.bench.peers.bed_rate", "--engine", "deme",
                                     "--sizes", str(n), "--cases", case, "--dt", repr(args.dt), "--steps",
                                     str(args.steps), "--settle", repr(args.settle), "--gpu", str(args.gpu),
                                     *(["--beds", str(args.beds)] if args.beds else []),
                                     "--row-to", str(out)]).returncode
                if not out.is_file():
                    print(f"deme n={n} {case}: its process ended (exit code {rc}) before its row", flush=True)
                    continue
                rows.append(json.loads(out.read_text()))
            print(row_line("deme", rows[-1]) + (f" (its process then ended with exit code {rc})" if rc else ""),
                  flush=True)
    return rows


def deme_child(deme, args):
    """One DEME row, in the process deme_rows started: the row is written, then the process ends
    without DEME's destructor (the end of the process returns the GPU; where DEME ran on a stand-in
    CUDA runtime, its destructor freed a pinned buffer twice and wrote into a freed one)."""
    b = bed(args.sizes[0], args.cases[0], args.dt, args.steps, args.settle, start=load_start(args.beds, args.sizes[0]))
    row, _solver = run_deme(deme, args.gpu, b)
    args.row_to.write_text(json.dumps(row))
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def main(argv=None) -> int:
    args = parse(argv)
    if args.compare is not None:
        try:
            path = compare(args.compare)
        except CompareError as exc:
            print(f"bed_rate --compare: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {path}")
        return 0
    meta = {"engine": args.engine, "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "command": "python -m impetus_ros.bench.peers.bed_rate " + " ".join(sys.argv[1:] if argv is None else argv),
            "start": "lattice" if args.beds is None else f"settled beds of {args.beds}"}
    if args.engine in ("ours", "deme") and args.beds is not None and args.row_to is None:
        for n in args.sizes:  # a missing bed, or one saved still moving, is said before any work
            try:
                checked_bed(args.beds, n)
            except (FileNotFoundError, BedError) as exc:
                print(f"bed_rate --beds: {exc}", file=sys.stderr)
                return 2
    if args.engine == "settle":
        from ..results_files import bench_device
        device = bench_device(args.device)
        refused = 0
        for n in args.sizes:  # each size on its own: one still moving does not stop the others
            try:
                print(settle_ours(n, args.settle, args.dt, device, args.out), flush=True)
            except NotAtRest as exc:
                print(f"bed_rate --engine settle: {exc}", file=sys.stderr)
                refused += 1
        return 2 if refused else 0
    if args.engine == "deme":
        try:
            import deme
        except ImportError as exc:
            print(f"bed_rate: cannot import deme ({exc}); pip install \"deme[cuda12]\"", file=sys.stderr)
            return 2
        if args.row_to is not None:
            deme_child(deme, args)
        meta |= {"card": card_name(args.gpu), "device": f"cuda:{args.gpu}",
                 "code": f"DEME {getattr(deme, '__version__', '?')}"}
        rows = deme_rows(args)
    else:
        import warp as wp

        from ..results_files import bench_device
        from ..source_commit import source_commit

        device = bench_device(args.device)
        meta |= {"card": wp.get_device(device).name, "device": device,
                 "code": f"impetus_ros {source_commit() or '?'} (warp {wp.__version__}"
                         + "".join(f", --{k.replace('_', '-')} {v}" for k, v in
                                   (("max_registers", args.max_registers), ("block_dim", args.block_dim))
                                   if v is not None) + ")",
                 "launch": DEFAULT_LAUNCH | launch_given(args)}
        rows = ours_rows(args, device)
    print(f"wrote {write_rows(args.out, meta, rows)}")
    return 0


if __name__ == "__main__":
    keep_jit_cache()
    sys.exit(main())
