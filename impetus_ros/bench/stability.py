"""Stability matrix: stiff and extreme cases, each ending finite or with a clear diagnostic.

    python -m impetus_ros.bench.stability [--device cuda] [--scale 4]

One row per case: finite or not, energy growth, max penetration (in radii), dropped particles,
and what the engine did (ran, substepped, refused with its message, clamped the separation speed).
test/test_stability_matrix.py pins this matrix on the CPU at small N (scale 1).
Results: impetus_ros/bench/results/stability_<device>.md
"""
from __future__ import annotations

import argparse
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impetus_ros.physics import SceneError, SimulationFault, World
from impetus_ros.physics.scene import OLD_GRID_KEY
from impetus_ros.physics.contact_law import critical_dt, damping_for_restitution

from .results_files import device_tag

RESULTS = Path(__file__).parent / "results"
R = 0.02  # particle radius of the matrix scenes
MASS = 1000.0 * 4 / 3 * math.pi * R ** 3


@dataclass
class Row:
    case: str
    finite: bool
    energy_growth: float  # max over time of (KE + PE) - initial, J (PE = m g z)
    max_penetration: float  # in radii of the smallest particle
    dropped: int
    action: str
    wall: float
    e0: float = 0.0  # initial KE + PE, J
    max_speed: float = 0.0  # fastest particle seen, m/s
    release_bound: float = 0.0  # J: every particle leaving an overlap at max_separation_speed
    rebound: float | None = None  # impact cases: measured restitution (rebound / impact speed)
    restitution: float | None = None  # the material's
    # The same outcome as numbers and objects, for tests (`action` says it in words):
    fault: Exception | None = None  # the SceneError that refused the scene or the fault that stopped it
    substeps: tuple[int, int] = (1, 1)  # fewest and most substeps a step took
    clearance: float | None = None  # impact cases, m: > 0 while nothing has passed through a surface
    mass_ratio: float = 1.0  # heaviest / lightest particle
    warnings: tuple[str, ...] = ()  # what the engine logged as warnings, once each


def pile(n_side, *, solver="dem", grid="sorted", stiffness=2e3, dt=2e-4, substeps=None,
         ball=False, spacing=2.1 * R, extra=(), mass=None, walls=True):
    world = {"dt": dt, "solver": solver, "neighbours": OLD_GRID_KEY[grid]}
    if substeps is not None:
        world["substeps"] = substeps
    block = {"lower": [-n_side * R, -n_side * R, 0.1 * R], "upper": [n_side * R, n_side * R, 2 * n_side * R],
             "radius": R, "spacing": spacing, "jitter": 0.05}  # no initial overlap at 2.1 r
    if mass:
        block["mass"] = mass
    s = {"world": world, "material": {"restitution": 0.3, "friction": 0.4, "stiffness": stiffness},
         "particles": [{"block": block}, *extra],
         "planes": [{"normal": [0, 0, 1]}] + ([{"normal": [1, 0, 0], "offset": 0.5},
                    {"normal": [-1, 0, 0], "offset": 0.5}, {"normal": [0, 1, 0], "offset": 0.5},
                    {"normal": [0, -1, 0], "offset": 0.5}] if walls else [])}
    if ball:
        s["control_sphere"] = {"position": [-0.45, 0.0, n_side * R], "radius": 3 * R}
    return s


def energy(world) -> float:
    s = world.stats()
    return s["kinetic_energy"] + s["potential_energy"]


class _Warnings(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def run_case(name, scene, steps, device, drive=None, check=None) -> Row:
    t0 = time.perf_counter()
    warnings = _Warnings()
    logging.getLogger("impetus_ros.physics").addHandler(warnings)
    try:
        row = _run_case(name, scene, steps, device, drive, check)
    finally:
        logging.getLogger("impetus_ros.physics").removeHandler(warnings)
    if warnings.messages:
        row.warnings = tuple(dict.fromkeys(warnings.messages))
        row.action += "; warned: " + " / ".join(row.warnings)
    row.wall = time.perf_counter() - t0
    return row


def _run_case(name, scene, steps, device, drive=None, check=None) -> Row:
    t0 = time.perf_counter()
    try:
        w = World.from_scene(scene, device=device)
    except SceneError as exc:
        return Row(name, True, 0.0, 0.0, 0, f"refused: {exc}", time.perf_counter() - t0, fault=exc)
    substeps = {w.substeps}
    e0, growth, pen, dropped, action, top = energy(w), 0.0, 0.0, 0, "", 0.0
    r_min = float(w.radius.min()) if w.count else 1.0
    try:
        chunk = max(1, steps // 20)
        for k in range(0, steps, chunk):
            if drive:
                drive(w, k)
            w.step(chunk)
            substeps.add(w.substeps)
            st = w.stats()
            growth = max(growth, st["kinetic_energy"] + st["potential_energy"] - e0)
            pen = max(pen, st["max_penetration"] / r_min)
            dropped = max(dropped, st["dropped_particles"])
            top = max(top, st["max_speed"])
    except SimulationFault as exc:
        return Row(name, False, growth, pen, dropped, f"stopped: {exc}", time.perf_counter() - t0, fault=exc,
                   substeps=(min(substeps), max(substeps)))
    action = (f"substepped x{min(substeps)}" + (f"..{max(substeps)}" if len(substeps) > 1 else "")
              if max(substeps) > 1 else "ran") + action
    finite = all(np.isfinite(a).all() for a in (*w.state().values(), *w.body_state().values()))
    row = Row(name, finite, growth, pen, dropped, action, time.perf_counter() - t0, e0,
              max_speed=top, release_bound=0.5 * float(w.mass.sum()) * w.v_cap ** 2,
              restitution=w.restitution, substeps=(min(substeps), max(substeps)),
              mass_ratio=float(w.mass.max() / w.mass.min()) if w.count else 1.0)
    row.action += f"; fastest {top:.3g} m/s (release cap {w.v_cap:g})"
    if check:
        label, row.rebound, row.clearance = check(w)
        row.action += "; " + label
    return row


def cases(scale: int):
    """(name, scene, steps, drive, check) for each case; scale multiplies the particle counts."""
    n = 3 * scale  # pile half-width in radii: (n)^2 * 2n / 8 ~ n^3 particles
    k = 2e3
    m_eff = 0.5 * MASS
    limit = critical_dt(k, m_eff, damping_for_restitution(0.3))
    out = [
        ("stiff contacts (stiffness x1e3 at dt 2e-4)", pile(n, stiffness=k * 1e3), 200, None, None),
        ("dt at 0.9x the stable limit", pile(n, dt=0.9 * limit, substeps=1), 200, None, None),
        ("dt at 1.5x the stable limit", pile(n, dt=1.5 * limit, substeps=1), 200, None, None),
        ("dt at 1.5x the stable limit, substeps auto", pile(n, dt=1.5 * limit), 200, None, None),
    ]
    for v in (100.0, 1000.0):
        plane_hit = pile(n, extra=[{"position": [0.3, 0.3, 0.1], "radius": R, "velocity": [0, 0, -v]}])
        out.append((f"impact {v:g} m/s on the floor plane", plane_hit, 500, None, above_floor(v)))
        pair = {"world": {"dt": 1e-4, "gravity": [0, 0, 0]},
                "material": {"restitution": 0.5, "friction": 0.3, "stiffness": 2e3},
                "particles": [{"position": [0, 0, 0], "radius": R, "velocity": [v, 0, 0]},
                              {"position": [0.1, 0, 0], "radius": R}]}
        out.append((f"impact {v:g} m/s particle on particle", pair, 500, None, passed_through(v)))
    dense = {"world": {"dt": 1e-4, "neighbours": "verlet_list"}, "material": {"stiffness": 2e3},
             "particles": [{"random": {"count": 100 * scale, "lower": [0, 0, 0.1],
                                       "upper": [2 * R, 2 * R, 0.1 + 2 * R], "radius": R}}],
             "planes": [{"normal": [0, 0, 1]}]}
    out.append((f"dense packing ({100 * scale} centres in one 2r cell), sorted", dense, 300, None, None))
    dense_slots = {**dense, "world": {"dt": 1e-4, "neighbours": "slots"}}
    out.append((f"dense packing ({100 * scale} centres in one 2r cell), slots", dense_slots, 300, None, None))
    out.append(("coincident centres (10 at one point)",
                {"world": {"dt": 1e-4, "gravity": [0, 0, 0]},
                 "particles": [{"position": [0, 0, 0], "radius": R}] * 10}, 300, None, None))
    big = {"position": [0.0, 0.0, 2 * n * R + 51 * R], "radius": 50 * R}  # resting on the pile top
    out.append(("radius ratio 1:50 (big sphere, same density, on the pile)", pile(n, extra=[big], walls=False),
                1000, None, None))
    out.append(("radius ratio 1:50, big sphere as light as 100 small ones",
                pile(n, extra=[{**big, "mass": 100 * MASS}], walls=False), 1000, None, None))
    heavy = [{"position": [0.0, 0.0, 2 * n * R + 1.5 * R], "radius": R, "mass": MASS * 1e5}]
    out.append(("mass ratio 1:1e5 (heavy sphere on the pile)", pile(n, extra=heavy), 1000, None, None))
    out.append(("deep initial overlaps (spacing 0.5 r)", pile(n, spacing=0.5 * R), 300, None, None))
    out.append(("N = 0", {"particles": [], "planes": [{"normal": [0, 0, 1]}],
                          "control_sphere": {"position": [0, 0, 1], "radius": 0.1}}, 100, None, None))
    out.append(("N = 1", {"particles": [{"position": [0, 0, 0.5], "radius": R}],
                          "planes": [{"normal": [0, 0, 1]}]}, 100, None, None))
    out.append(("control sphere at 100 m/s through the pile", pile(n, ball=True), 300, sweep_ball, None))
    # rigid bodies: a box of 4 x 4 x 2 spheres of radius R
    box = {"size": [8 * R, 8 * R, 4 * R], "sphere_radius": R}
    top = 2 * n * R + 2.5 * R
    out.append(("rigid body 1e3x a grain's mass on the pile",
                {**pile(n), "bodies": [{"box": box, "position": [0, 0, top], "mass": 1e3 * MASS}]},
                1000, None, body_above_floor(None)))
    out.append(("rigid body at 100 m/s onto the pile and floor",
                {**pile(n), "bodies": [{"box": box, "position": [0.3, 0.3, 0.3], "velocity": [0, 0, -100.0]}]},
                500, None, body_above_floor(100.0)))
    return out


# A check(world) returns (what it saw, in words; the rebound or None; the clearance in m).
def body_above_floor(v):
    """Every body sphere still above the floor; with an impact speed, the body's rebound."""
    def check(world):
        z = world.body_spheres()["position"][:, 2]
        tunnel = "no tunnelling (body above the floor)" if z.min() > 0 else f"TUNNELLED: sphere z min {z.min():.3g}"
        if v is None:
            return f"{tunnel}; body rests at z {world.body_state()['position'][0, 2]:.3g} m", None, float(z.min())
        e = float(world.body_state()["velocity"][0, 2]) / v
        return f"{tunnel}; body rebound at {e:.3g} of the impact speed", e, float(z.min())
    return check


def sweep_ball(world, k):
    x = -0.45 + 100.0 * world.time
    world.set_control_sphere([x if x < 0.45 else 0.45, 0.0, 0.05], [100.0 if x < 0.45 else 0.0, 0, 0])


def above_floor(v):
    def check(world):
        st = world.state()
        z = st["position"][:, 2]
        e = float(st["velocity"][-1, 2]) / v  # the impactor, rising since its bounce (g t << e v)
        tunnel = "no tunnelling (all above the floor)" if z.min() > 0 else f"TUNNELLED: z min {z.min():.3g}"
        return f"{tunnel}; rebound at {e:.3g} of the impact speed", e, float(z.min())
    return check


def passed_through(v):
    def check(world):
        st = world.state()
        x = st["position"][:, 0]
        e = float(st["velocity"][1, 0] - st["velocity"][0, 0]) / v
        tunnel = ("no tunnelling (order kept)" if x[0] < x[1]
                  else "TUNNELLED: the pair passed through each other (travel per step > diameter)")
        return f"{tunnel}; separating at {e:.3g} of the impact speed", e, float(x[1] - x[0])
    return check


def run_matrix(scale: int = 1, device: str | None = "cpu") -> list[Row]:
    return [run_case(name, scene, steps, device, drive, check)
            for name, scene, steps, drive, check in cases(scale)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--scale", type=int, default=2, help="multiplies the particle counts")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    import warp as wp
    wp.config.quiet = True
    wp.init()
    card = wp.get_device(args.device).name
    rows = run_matrix(args.scale, args.device)
    lines = [f"Stability matrix on **{card}** ({args.device}), scale {args.scale}, "
             f"{time.strftime('%Y-%m-%d %H:%M')}.", "",
             "| case | finite | energy growth [J] | max penetration [r] | dropped | what the engine did |",
             "|---|---|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r.case} | {'yes' if r.finite else 'NO'} | {r.energy_growth:.3g} | "
                     f"{r.max_penetration:.3g} | {r.dropped} | {r.action} |")
        print(f"{r.case:55s} finite={r.finite!s:5s} dE={r.energy_growth:9.3g} J  pen={r.max_penetration:7.3g} r  "
              f"dropped={r.dropped:4d}  {r.action}")
    tag = device_tag(args.device, card)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"stability_{tag}.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / f'stability_{tag}.md'}")


if __name__ == "__main__":
    main()
