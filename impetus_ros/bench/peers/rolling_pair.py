"""Two small scenes that tell our rolling-resistance law from Chrono DEM-Engine's (DEME 3.0.19),
each run in both engines with the same grains, material and time step:

    python -m impetus_ros.bench.peers.rolling_pair --engine ours [--device cpu] --out DIR
    python -m impetus_ros.bench.peers.rolling_pair --engine deme [--gpu 0] --out DIR
    python -m impetus_ros.bench.peers.rolling_pair --compare DIR

The grains are config/plate_sinkage.yaml's sand (Hertz-Mindlin, E, nu, e, mu, mu_r as DEME's
Crr, density), radius R = 5 mm, dt 5e-5 s, gravity -9.81 z; a floor at z = 0 (ours: a box
collider, rigid; DEME: its box domain's floor, RIGID_E x the grains' E) on which the grains have
no friction (a pair value in both), so nothing but the rolling laws acts on their spins:
  wall  one grain resting on the floor, spinning about y, with the grains' mu_r against the
        floor. Both laws resist its rolling on a wall with mu_r R F_n (ours: EPSD at its cap, R* =
        R; DEME: the "torque-only force" Crr |F_n| at the contact point, lever R), F_n = m g:
        its spin slows at mu_r R m g / I, I = 2/5 m R^2, in both.
  gear  grain A resting on grain B, B on the floor (no rolling resistance there): A spins +w,
        B -w about y, so their contact points move together (no slip: no friction). EPSD resists
        their relative rolling w_A - w_B with mu_r R* F_n, R* = R / 2, F_n = A's weight: each spin
        slows at mu_r (R / 2) m g / I. DEME's term acts along the contact points' velocity from
        spin (rotVelCPB - rotVelCPA in its FullHertzianForceModel.cu), zero here: none.
Each engine starts the grains at rest on their contacts' Hertz overlaps under the weights they
carry (DEME's floor is stiffer), with the spins set; the rate is the least-squares slope of each
grain's spin about y over WINDOW (after the contacts are older than a collision time, DEME's
condition for its term, and the EPSD spring is at its cap). Each row gives both laws' prediction
beside the measurement; a grain's drift off its start (x, y) is the stack's check.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .. import terramechanics as tm

R = 0.005
DT = 5.0e-5
G = 9.81
W0 = 20.0  # rad/s: the start spin (the wall case stops after ~80 ms)
WINDOW = (0.010, 0.040)  # s: the spin's slope is fitted over this
RECORD_EVERY = 20  # steps between spin reads
RIGID_E = 1000.0  # DEME's floor, x the grains' E (as bed_rate and deme_terramechanics)
CASES = ("wall", "gear")


def sand() -> dict:
    m = tm.read_scene(tm.PLATE_SCENE)["material"]
    return {"E": float(m["youngs_modulus"]), "nu": float(m["poisson_ratio"]), "e": float(m["restitution"]),
            "mu": float(m["friction"]), "mu_r": float(m["rolling_friction"]), "density": float(m["density"])}


def grain_mass(mat: dict) -> float:
    return mat["density"] * 4.0 / 3.0 * math.pi * R ** 3


def hertz_overlap(force: float, e_star: float, r_star: float) -> float:
    """The overlap at which F = 4/3 E* sqrt(R*) d^1.5 carries ``force``."""
    return (force / (4.0 / 3.0 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)


def start(case: str, mat: dict, floor_e: float | None) -> tuple[list, list]:
    """(centres, spins about y) bottom grain first; ``floor_e``: the floor's E (None: rigid)."""
    nu, E = mat["nu"], mat["E"]
    weight = grain_mass(mat) * G
    floor_star = 1.0 / ((1 - nu ** 2) / E + (0.0 if floor_e is None else (1 - nu ** 2) / floor_e))
    pair_star = E / (2.0 * (1 - nu ** 2))
    if case == "wall":
        return [[0.0, 0.0, R - hertz_overlap(weight, floor_star, R)]], [W0]
    if case != "gear":
        raise ValueError(f"case: one of {', '.join(CASES)}, got {case!r}")
    z_b = R - hertz_overlap(2 * weight, floor_star, R)
    return [[0.0, 0.0, z_b], [0.0, 0.0, z_b + 2 * R - hertz_overlap(weight, pair_star, R / 2)]], [-W0, W0]


def predicted(case: str, mat: dict) -> dict:
    """dw/dt of each grain (bottom first) under each law, rad/s^2 (signed)."""
    i_over_m = 0.4 * R ** 2
    if case == "wall":
        return {"ours": [-mat["mu_r"] * R * G / i_over_m], "deme": [-mat["mu_r"] * R * G / i_over_m]}
    epsd = mat["mu_r"] * 0.5 * R * G / i_over_m
    return {"ours": [epsd, -epsd], "deme": [0.0, 0.0]}


def slope(t: np.ndarray, w: np.ndarray) -> float:
    keep = (t >= WINDOW[0]) & (t <= WINDOW[1])
    return float(np.polyfit(t[keep], w[keep], 1)[0])


def row(case: str, engine: str, t, spins, xy, mat) -> dict:
    spins = np.asarray(spins, float)
    return {"case": case, "engine": engine,
            "rate": [slope(np.asarray(t), spins[:, k]) for k in range(spins.shape[1])],
            "predicted": predicted(case, mat), "spin_end": spins[-1].tolist(),
            "drift": float(np.max(np.abs(np.asarray(xy, float)))), "t_end": float(t[-1])}


# ---- ours ---------------------------------------------------------------------------------------

def ours_scene(case: str, mat: dict) -> dict:
    grain = {"model": "hertz_mindlin", "youngs_modulus": mat["E"], "poisson_ratio": mat["nu"],
             "restitution": mat["e"], "friction": mat["mu"], "rolling_friction": mat["mu_r"],
             "density": mat["density"]}
    floor_rolling = mat["mu_r"] if case == "wall" else 0.0
    x, spins = start(case, mat, None)
    return {"world": {"dt": DT, "gravity": [0, 0, -G], "solver": "dem", "precision": "float32"},
            "material": grain, "materials": {"floor": dict(grain)},
            "material_pairs": [{"materials": ["default", "floor"], "friction": 0.0,
                                "rolling_friction": floor_rolling}],
            "colliders": [{"name": "floor", "shape": {"box": {"size": [0.1, 0.1, 0.02]}},
                           "position": [0, 0, -0.01], "material": "floor"}],
            "particles": [{"position": p, "radius": R, "angular_velocity": [0, w, 0]}
                          for p, w in zip(x, spins)]}


def run_ours(case: str, mat: dict, device: str) -> dict:
    from impetus_ros.physics import World
    world = World.from_scene(ours_scene(case, mat), device=device)
    t, spins, xy = [0.0], [world.state()["angular_velocity"][:, 1].copy()], []
    while t[-1] < WINDOW[1] + 0.5 * RECORD_EVERY * DT:
        world.step(RECORD_EVERY)
        s = world.state()
        t.append(world.time)
        spins.append(s["angular_velocity"][:, 1].copy())
        xy.append(s["position"][:, :2].copy())
    return row(case, "ours", t, spins, xy, mat)


# ---- DEME ---------------------------------------------------------------------------------------

def run_deme(case: str, mat: dict, gpu: int) -> dict:
    import deme
    from .deme_terramechanics import advance
    try:
        sim = deme.DEMSolver([gpu])
    except TypeError:
        sim = deme.DEMSolver(1)
    sim.SetVerbosity("ERROR")
    props = {"E": mat["E"], "nu": mat["nu"], "CoR": mat["e"], "mu": mat["mu"], "Crr": mat["mu_r"]}
    grains = sim.LoadMaterial(props)
    floor = sim.LoadMaterial(dict(props, E=RIGID_E * mat["E"]))
    sim.SetMaterialPropertyPair("mu", grains, floor, 0.0)
    sim.SetMaterialPropertyPair("Crr", grains, floor, mat["mu_r"] if case == "wall" else 0.0)
    sim.InstructBoxDomainDimension((-0.05, 0.05), (-0.05, 0.05), (0.0, 0.05))
    sim.InstructBoxDomainBoundingBC("top_open", floor)
    x, w = start(case, mat, RIGID_E * mat["E"])
    sphere = sim.LoadSphereType(grain_mass(mat), R, grains)
    batch = sim.AddClumps([sphere] * len(x), x)
    sim.SetGravitationalAcceleration([0.0, 0.0, -G])
    sim.SetInitTimeStep(DT)
    sim.SetMaxVelocity(5.0)
    tracker = sim.Track(batch)
    sim.Initialize()
    for k, s in enumerate(w):  # (a clump batch takes linear velocities only, from Python)
        tracker.SetAngVel([0.0, s, 0.0], k)

    def read():
        spin = [float(np.asarray(tracker.AngVelGlobal(k), float)[1]) for k in range(len(x))]
        pos = [np.asarray(tracker.Pos(k), float)[:2] for k in range(len(x))]
        return spin, np.array(pos)

    t, spins, xy = [0.0], [read()[0]], []
    steps = 0
    while t[-1] < WINDOW[1] + 0.5 * RECORD_EVERY * DT:
        advance(sim, RECORD_EVERY, DT)
        steps += RECORD_EVERY
        s, p = read()
        t.append(steps * DT)
        spins.append(s)
        xy.append(p)
    return row(case, "deme", t, spins, xy, mat)


# ---- report -------------------------------------------------------------------------------------

def card(device: str, gpu: int) -> str:
    if device == "cpu":
        return "cpu"
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader", "-i", str(gpu)],
                             capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        out = ""
    return out or device


def report(rows: list[dict], cards: dict, commits: dict) -> str:
    mat = sand()
    lines = ["# Rolling resistance between grains: ours and DEME on two small scenes", "",
             f"Sand of config/plate_sinkage.yaml (mu {mat['mu']}, mu_r {mat['mu_r']}, E {mat['E']:g} Pa), "
             f"R {R * 1e3:g} mm, dt {DT:g} s, start spin {W0:g} rad/s; rates are the slope of each grain's "
             f"spin about y over {WINDOW[0] * 1e3:g}-{WINDOW[1] * 1e3:g} ms. "
             + "; ".join(f"{'DEME 3.0.19' if e == 'deme' else 'ours'} on {c} (impetus_ros {commits.get(e)})"
                         for e, c in cards.items())
             + ". `python -m impetus_ros.bench.peers.rolling_pair` (its docstring has the scenes).", "",
             "| case | grain | engine | dw/dt measured (rad/s^2) | EPSD (ours) predicts | DEME's law predicts "
             "| spin at end (rad/s) | drift in x, y (um) |",
             "|---|---|---|---:|---:|---:|---:|---:|"]
    names = {"wall": ["the grain"], "gear": ["B (bottom)", "A (top)"]}
    for r in sorted(rows, key=lambda r: (CASES.index(r["case"]), r["engine"])):
        for k, rate in enumerate(r["rate"]):
            lines.append(f"| {r['case']} | {names[r['case']][k]} | {r['engine']} | {rate:.1f} | "
                         f"{r['predicted']['ours'][k]:.1f} | {r['predicted']['deme'][k]:.1f} | "
                         f"{r['spin_end'][k]:.2f} | {r['drift'] * 1e6:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.peers.rolling_pair", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--engine", choices=("ours", "deme"))
    ap.add_argument("--compare", type=Path, help="write DIR/rolling_pair.md from DIR's rolling_pair_*.json")
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    ap.add_argument("--device", default="cpu", help="ours: a Warp device")
    ap.add_argument("--gpu", type=int, default=0, help="DEME: the GPU index")
    ap.add_argument("--out", type=Path, default=Path("."))
    a = ap.parse_args(argv)
    if a.compare:
        got = [json.loads(p.read_text()) for p in sorted(a.compare.glob("rolling_pair_*.json"))]
        if not got:
            print(f"rolling_pair: no rolling_pair_*.json in {a.compare}", file=sys.stderr)
            return 2
        text = report([r for g in got for r in g["rows"]], {g["engine"]: g["card"] for g in got},
                      {g["engine"]: g.get("commit") for g in got})
        (a.compare / "rolling_pair.md").write_text(text)
        print(text)
        return 0
    if a.engine is None:
        ap.error("--engine or --compare")
    a.out.mkdir(parents=True, exist_ok=True)
    probe = a.out / ".rolling_pair_write_check"
    probe.write_text("")
    probe.unlink()
    mat = sand()
    rows = []
    for case in a.cases:
        t0 = time.perf_counter()
        r = run_ours(case, mat, a.device) if a.engine == "ours" else run_deme(case, mat, a.gpu)
        rows.append(r)
        print(f"{a.engine} {case}: dw/dt {', '.join(f'{v:.1f}' for v in r['rate'])} rad/s^2 "
              f"(EPSD {', '.join(f'{v:.1f}' for v in r['predicted']['ours'])}; DEME's law "
              f"{', '.join(f'{v:.1f}' for v in r['predicted']['deme'])}); drift {r['drift'] * 1e6:.2f} um "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)
    where = card(a.device if a.engine == "ours" else "cuda", a.gpu)
    from ..source_commit import source_commit
    (a.out / f"rolling_pair_{a.engine}.json").write_text(json.dumps({"engine": a.engine, "card": where,
                                                                      "commit": source_commit(), "rows": rows},
                                                                     indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
