"""Error against run time: what each configuration's speed buys in accuracy.

    python -m impetus_ros.bench.accuracy [--device cuda] [--quick] [--skip-piles] [--only a,b]

Analytic scenes (error against theory):
  rebound   sphere on a plane at 0.5, 2, 5 m/s: |e_measured / e - 1|, worst speed
  pair      head-on impact, masses 0.1 and 0.3 kg: max(|e error|, |momentum error| / p0)
  roll      sliding to rolling: max(|v_end / (5/7 v0) - 1|, |t_roll / (2 v0 / (7 mu g)) - 1|)
  oblique   plane impacts at 20..70 deg from the normal: rebound tangential velocity and spin
            against rigid-body impact theory with Coulomb friction, worst angle, relative to |v|
  incline   a rigid box (4x3x2 spheres) sliding down a 30 deg plane, mu 0.3:
            |a / g (sin - mu cos) - 1| (dem only: the impulse solver refuses bodies)
  tumble    a free box spun near its intermediate axis for 10 s (it flips): worst of the
            relative drifts of angular momentum and kinetic energy
Many-particle scenes (error against a float64 reference run at a quarter of the smallest dt):
  dense_pile (10,648 spheres) and default (2,560): top-surface height profile (8x8 bins, 90th
  percentile of particle tops per bin; RMS difference in radii),
  packing fraction, kinetic-energy history (RMS / peak), max penetration (in radii).
Each row: scene, solver, grid, precision, dt, wall seconds per simulated second, errors.
Writes results/accuracy_<device>.{csv,json,png,md}.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.physics import World, load_scene
from impetus_ros.physics.scene import OLD_GRID_KEY

from .results_files import bench_device, device_tag

RESULTS = Path(__file__).parent / "results"
REPO = Path(__file__).resolve().parents[2]
G = 9.81


def timed_run(make, sim_time, sample=None, sample_every=None):
    """Build a world (kernels warmed on a throwaway copy), run sim_time, return (wall/sim s, world)."""
    make().step(1)  # compile or load this variant outside the timing
    w = make()
    n_steps = max(1, round(sim_time / w.dt))
    chunk = max(1, round(sample_every / w.dt)) if sample_every else n_steps
    t0 = time.perf_counter()
    done = 0
    while done < n_steps:
        k = min(chunk, n_steps - done)
        w.step(k)
        done += k
        if sample:
            sample(w)
    wp.synchronize_device(w.device)
    return (time.perf_counter() - t0) / (done * w.dt), w


def one_sphere(v, w0=(0, 0, 0), *, z=None, e=0.5, mu=0.0, k=1e5, m=0.1, r=0.05, gravity=0.0,
               solver="dem", precision="float64", dt=1e-4, device=None):
    z = r + 1e-4 if z is None else z
    return lambda: World.from_scene({
        "world": {"dt": dt, "solver": solver, "precision": precision, "gravity": [0, 0, -gravity]},
        "material": {"restitution": e, "friction": mu, "stiffness": k},
        "particles": [{"position": [0, 0, z], "velocity": list(v), "angular_velocity": list(w0),
                       "radius": r, "mass": m}],
        "planes": [{"normal": [0, 0, 1]}], "collisions": {"particles": False}}, device=device)


def rebound(cfg):
    e, worst, wall = 0.5, 0.0, 0.0
    for v0 in (0.5, 2.0, 5.0):
        t, w = timed_run(one_sphere((0, 0, -v0), e=e, **cfg), 0.01)
        wall += t / 3
        worst = max(worst, abs(w.state()["velocity"][0, 2] / v0 / e - 1))
    return wall, {"error": worst}


def pair(cfg):
    e, v0, m1, m2, r = 0.5, 2.0, 0.1, 0.3, 0.05
    device, precision, dt, solver, grid = (cfg["device"], cfg["precision"], cfg["dt"], cfg["solver"],
                                           cfg["grid"])
    make = lambda: World.from_scene({  # noqa: E731
        "world": {"dt": dt, "solver": solver, "neighbours": OLD_GRID_KEY[grid], "precision": precision,
                  "gravity": [0, 0, 0]},
        "material": {"restitution": e, "friction": 0.0, "stiffness": 1e5},
        "particles": [{"position": [-(r + 1e-4), 0, 0], "velocity": [v0, 0, 0], "radius": r, "mass": m1},
                      {"position": [r + 1e-4, 0, 0], "radius": r, "mass": m2}]}, device=device)
    wall, w = timed_run(make, 0.01)
    v = w.state()["velocity"].astype(np.float64)
    e_err = abs((v[1, 0] - v[0, 0]) / v0 / e - 1)
    p_err = abs(m1 * v[0, 0] + m2 * v[1, 0] - m1 * v0) / (m1 * v0)
    return wall, {"error": max(e_err, p_err), "restitution_error": e_err, "momentum_error": p_err}


def roll(cfg):
    v0, mu, m, k, r = 2.0, 0.3, 0.1, 1e5, 0.05
    t_theory = 2 * v0 / (7 * mu * G)
    z = r - m * G / k if cfg["solver"] == "dem" else r
    slip_t = []

    def sample(w):
        s = w.state()
        if not slip_t and abs(s["velocity"][0, 0] - s["angular_velocity"][0, 1] * r) < 1e-3 * v0:
            slip_t.append(w.time)

    wall, w = timed_run(one_sphere((v0, 0, 0), z=z, e=0.3, mu=mu, gravity=G, **cfg), 1.5 * t_theory,
                        sample, 1e-3)
    v_err = abs(w.state()["velocity"][0, 0] / (5 / 7 * v0) - 1)
    t_err = abs(slip_t[0] / t_theory - 1) if slip_t else 1.0
    return wall, {"error": max(v_err, t_err), "speed_error": v_err, "time_error": t_err}


def oblique_theory(vt, vn, e, mu):
    """Rebound (vt', omega' r) of a solid sphere hitting a plane, rigid-body impact + Coulomb."""
    jn = (1 + e) * vn  # per unit mass
    if mu * jn >= 2 / 7 * vt:  # slip stops during the impact: leaves rolling
        return 5 / 7 * vt, -5 / 7 * vt
    return vt - mu * jn, -2.5 * mu * jn


def oblique(cfg):
    e, mu, v, r = 0.5, 0.3, 2.0, 0.05
    worst, wall = 0.0, 0.0
    angles = (20, 35, 50, 70)
    for deg in angles:
        vt, vn = v * math.sin(math.radians(deg)), v * math.cos(math.radians(deg))
        t, w = timed_run(one_sphere((vt, 0, -vn), e=e, mu=mu, **cfg), 0.01)
        wall += t / len(angles)
        s = w.state()
        vt_th, wr_th = oblique_theory(vt, vn, e, mu)
        # spin about +y rolls along +x: omega_y r = v_x; theory's omega' r is about -y
        wr = -s["angular_velocity"][0, 1] * r
        worst = max(worst, abs(s["velocity"][0, 0] - vt_th) / v, abs(wr - wr_th) / v)
    return wall, {"error": worst}


# ---- rigid bodies -----------------------------------------------------------------------------
BOX = {"size": [0.10, 0.06, 0.04], "sphere_radius": 0.01}


def incline(cfg):
    th, mu = math.radians(30.0), 0.3
    n = [math.sin(th), 0.0, math.cos(th)]
    down = np.array([math.cos(th), 0.0, -math.sin(th)])
    make = lambda: World.from_scene({  # noqa: E731
        "world": {"dt": cfg["dt"], "precision": cfg["precision"]},
        "material": {"stiffness": 1e4, "friction": mu, "restitution": 0.3},
        "collisions": {"particles": False}, "planes": [{"normal": n}], "particles": [],
        "bodies": [{"box": BOX, "position": (np.array(n) * 0.0199).tolist(), "density": 500,
                    "orientation": [0.0, math.sin(th / 2), 0.0, math.cos(th / 2)]}]},
        device=cfg["device"])
    ts, ss = [], []

    def sample(w):
        if w.time > 0.2:  # settled onto the plane
            ts.append(w.time)
            ss.append(float(w.body_state()["position"][0] @ down))
    wall, _ = timed_run(make, 1.2, sample, 0.05)
    a = 2.0 * np.polyfit(ts, ss, 2)[0]
    return wall, {"error": abs(a / (G * (math.sin(th) - mu * math.cos(th))) - 1)}


def tumble(cfg):
    make = lambda: World.from_scene({  # noqa: E731
        "world": {"dt": cfg["dt"], "precision": cfg["precision"], "gravity": [0, 0, 0]},
        "material": {"stiffness": 1e3}, "collisions": {"particles": False}, "particles": [],
        "bodies": [{"box": BOX, "position": [0, 0, 0], "density": 500,
                    "angular_velocity": [0.05, 5.0, 0.05]}]}, device=cfg["device"])
    w0 = make()
    L0, E0 = w0.body_angular_momentum()[0], w0.stats()["body_kinetic_energy"]
    wall, w = timed_run(make, 10.0)
    dL = float(np.linalg.norm(w.body_angular_momentum()[0] - L0) / np.linalg.norm(L0))
    dE = abs(w.stats()["body_kinetic_energy"] / E0 - 1)
    return wall, {"error": max(dL, dE), "momentum_error": dL, "energy_error": dE}


# ---- many-particle scenes ---------------------------------------------------------------------
def pile_metrics(w, ke_history):
    s = w.state()
    x, r = s["position"].astype(np.float64), s["radius"]
    lo, hi = x[:, :2].min(axis=0), x[:, :2].max(axis=0)
    bins = 8
    ij = np.clip(((x[:, :2] - lo) / (hi - lo + 1e-12) * bins).astype(int), 0, bins - 1)
    # top surface per bin: the 90th percentile of the particle tops, so one particle still
    # bouncing does not define the height of a bin (the max would)
    top = x[:, 2] + r
    height = np.zeros((bins, bins))
    for a in range(bins):
        for b in range(bins):
            sel = top[(ij[:, 0] == a) & (ij[:, 1] == b)]
            height[a, b] = np.percentile(sel, 90) if len(sel) else 0.0
    # packing fraction of the pile's central core: sphere volume of centres inside / core volume
    centre = 0.5 * (lo + hi)
    half = 0.25 * (hi - lo)
    z_top = np.median(height)
    core = (np.abs(x[:, 0] - centre[0]) < half[0]) & (np.abs(x[:, 1] - centre[1]) < half[1]) & \
           (x[:, 2] > 2 * r.max()) & (x[:, 2] < 0.5 * z_top)
    vol = 4 * half[0] * half[1] * (0.5 * z_top - 2 * r.max())
    phi = float(np.sum(4 / 3 * np.pi * r[core] ** 3) / vol) if vol > 0 else 0.0
    return {"height": height, "phi": phi, "ke": np.array(ke_history),
            "pen": w.stats()["max_penetration"] / float(r.min())}


def run_pile(scene_file, cfg, sim_time, dt):
    base = load_scene(scene_file)
    overrides = dict(dt=dt, solver=cfg["solver"], neighbours=OLD_GRID_KEY[cfg["grid"]],
                     precision=cfg["precision"])
    if cfg["grid"] == "slots":  # domain around the box, cells of one diameter
        cell = 2 * float(base.radius.max())
        lo = base.position.min(axis=0) - np.array([0.1, 0.1, 0.05])
        span = base.position.max(axis=0) - lo + 0.1
        overrides["slots_grid"] = {"dims": [int(math.ceil(s / cell)) for s in span],
                                   "lower": lo.tolist(), "cell_size": cell}
    make = lambda: World.from_scene(scene_file, device=cfg["device"], **overrides)  # noqa: E731
    ke = []
    wall, w = timed_run(make, sim_time, lambda w: ke.append(w.stats()["kinetic_energy"]), 0.02)
    return wall, pile_metrics(w, ke)


def compare(m, ref, r_mean):
    n = min(len(m["ke"]), len(ref["ke"]))
    ke_err = float(np.sqrt(np.mean((m["ke"][:n] - ref["ke"][:n]) ** 2)) / max(ref["ke"].max(), 1e-12))
    h_err = float(np.sqrt(np.mean((m["height"] - ref["height"]) ** 2)) / r_mean)
    return {"error": h_err, "height_rms_radii": h_err, "packing_fraction": m["phi"],
            "packing_fraction_error": abs(m["phi"] - ref["phi"]), "ke_history_error": ke_err,
            "max_penetration_radii": m["pen"], "max_penetration_error": abs(m["pen"] - ref["pen"])}


def configs(device, grids=True):
    for solver in ("dem", "impulse"):
        for grid in (("sorted", "slots") if grids else ("sorted",)):
            for precision in ("float32", "float64"):
                yield {"solver": solver, "grid": grid, "precision": precision, "device": device}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer step sizes, shorter piles")
    ap.add_argument("--skip-piles", action="store_true")
    ap.add_argument("--only", default=None,
                    help="comma-separated scenes to re-measure; the other rows of the stored "
                         "results for this device are kept")
    ap.add_argument("--pile-time", type=float, default=None, help="simulated seconds per pile run")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--from-json", type=Path, default=None,
                    help="only rewrite csv/md/png from an earlier run's json (e.g. one from a GPU "
                         "machine without matplotlib)")
    args = ap.parse_args(argv)
    if args.from_json:
        d = json.loads(args.from_json.read_text())
        tag = device_tag(d["device"], d["card"])
        return write(d["rows"], args.out, tag, d["card"], d["device"], d["date"])
    device = bench_device(args.device)
    card = wp.get_device(device).name
    only = set(args.only.split(",")) if args.only else None
    tag = device_tag(device, card)
    rows = []
    stored = args.out / f"accuracy_{tag}.json"
    if only and stored.exists():
        rows = [r for r in json.loads(stored.read_text())["rows"] if r["scene"] not in only]

    def record(scene, cfg, dt, wall, errs):
        row = {"scene": scene, "solver": cfg["solver"], "grid": cfg.get("grid", "-"),
               "precision": cfg["precision"], "dt": dt, "wall_per_sim_s": float(wall),
               **{k: float(v) for k, v in errs.items()}}
        rows.append(row)
        print(f"{scene:10s} {row['solver']:7s} {row['grid']:6s} {row['precision']:7s} dt={dt:8.1e}  "
              f"wall/sim-s={wall:9.3g}  error={errs['error']:.3g}", flush=True)

    dts = [2e-4, 1e-4, 3e-5, 1e-5] if not args.quick else [1e-4, 1e-5]
    body_dts = [1e-3, 5e-4, 2e-4, 1e-4] if not args.quick else [1e-3, 2e-4]
    for name, fn, uses_grid in (("rebound", rebound, False), ("pair", pair, True),
                                ("roll", roll, False), ("oblique", oblique, False),
                                ("incline", incline, False), ("tumble", tumble, False)):
        if only and name not in only:
            continue
        bodies = name in ("incline", "tumble")
        for cfg in configs(device, grids=uses_grid):
            if bodies and cfg["solver"] != "dem":
                continue
            for dt in (body_dts if bodies else dts):
                c = {**cfg, "dt": dt}
                if not uses_grid:
                    c.pop("grid")
                wall, errs = fn(c)
                record(name, cfg if uses_grid else {**cfg, "grid": "-"}, dt, wall, errs)

    if not args.skip_piles and not only:
        pile_time = args.pile_time or (0.3 if args.quick else 0.8)
        for scene_name, dts_pile in (("dense_pile", [4e-4, 2e-4, 1e-4]), ("default", [1e-3, 5e-4, 2.5e-4])):
            f = REPO / "config" / f"{scene_name}.yaml"
            if args.quick:
                dts_pile = dts_pile[:2]
            ref_cfg = {"solver": "dem", "grid": "sorted", "precision": "float64", "device": device}
            _, ref = run_pile(f, ref_cfg, pile_time, dts_pile[-1] / 4)
            r_mean = float(load_scene(f).radius.mean())
            print(f"{scene_name}: reference dem/sorted/float64 at dt {dts_pile[-1] / 4:g}, "
                  f"packing fraction {ref['phi']:.3f}")
            for cfg in configs(device):
                for dt in dts_pile:
                    wall, m = run_pile(f, cfg, pile_time, dt)
                    record(scene_name, cfg, dt, wall, compare(m, ref, r_mean))

    write(rows, args.out, tag, card, device)


def write(rows, out: Path, tag, card, device, date=None):
    date = date or time.strftime("%Y-%m-%d %H:%M")
    out.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in ("scene", "solver", "grid",
                  "precision", "dt", "wall_per_sim_s", "error"), k))
    with (out / f"accuracy_{tag}.csv").open("w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    (out / f"accuracy_{tag}.json").write_text(json.dumps({"device": device, "card": card,
                                                          "date": date, "rows": rows}, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    cols = 3
    rows_of_plots = math.ceil(len(scenes) / cols)
    fig, axes = plt.subplots(rows_of_plots, cols, figsize=(5.2 * cols, 4.2 * rows_of_plots),
                             squeeze=False, layout="constrained")
    for ax, scene in zip(axes.flat, scenes):
        sub = [r for r in rows if r["scene"] == scene]
        for key in dict.fromkeys((r["solver"], r["grid"], r["precision"]) for r in sub):
            pts = sorted(((r["wall_per_sim_s"], max(r["error"], 1e-16), r["dt"]) for r in sub
                          if (r["solver"], r["grid"], r["precision"]) == key), key=lambda p: -p[2])
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-" if key[0] == "dem" else "s--",
                      label="/".join(k for k in key if k != "-"), ms=4)
        ax.set_title(f"{scene} — {card}")
        ax.set_xlabel("wall seconds per simulated second")
        ax.set_ylabel("error (see accuracy.py)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(scenes):]:
        ax.axis("off")
    fig.suptitle(f"impetus_ros: error against run time on {card} ({device}); along each curve dt shrinks")
    fig.savefig(out / f"accuracy_{tag}.png", dpi=80)
    lines = [f"Error against run time on **{card}** ({device}), {date}. "
             "Best configuration per scene for each error level: lowest wall time per simulated second.", "",
             "| scene | solver | grid | precision | dt | wall s / sim s | error | notes |",
             "|---|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        notes = ", ".join(f"{k}={r[k]:.3g}" for k in ("packing_fraction", "ke_history_error",
                                                       "max_penetration_radii", "momentum_error")
                          if k in r and r[k] == r[k])
        lines.append(f"| {r['scene']} | {r['solver']} | {r['grid']} | {r['precision']} | {r['dt']:.1e} | "
                     f"{r['wall_per_sim_s']:.3g} | {r['error']:.3g} | {notes} |")
    (out / f"accuracy_{tag}.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / f'accuracy_{tag}.md'} and .csv/.json/.png")


if __name__ == "__main__":
    main()
