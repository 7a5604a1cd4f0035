"""The angle of repose against sliding and rolling friction (after Zhou, Xu, Yu & Zulli).

    python -m impetus_ros.bench.validation.heaps [--quick] [--device cpu|cuda] [--out DIR]

Y.C. Zhou, B.H. Xu, A.B. Yu, P. Zulli, "Numerical investigation of the angle of repose of
monosized spheres", Phys. Rev. E 64, 021301 (2001), and "An experimental and numerical study of
the angle of repose of coarse spheres", Powder Technology 125:45-54 (2002): heaps of monosized
spheres between two parallel walls (the "container thickness"); the angle rises with the sliding
and with the rolling friction coefficient and falls with the particle size and the thickness.

The heap here (CPU-small): a quasi-2D slot, ``THICK`` = 4 d between two frictional planes
(y = 0, y = 4d). A column of ~1,500 spheres (d = 10 mm, 2500 kg/m^3, linear law k_n 1e4 N/m,
e 0.3) fills a box L0 = 20 d wide and 24 d tall standing on a shelf (a static box, top at
z = 0, from the back wall x = 0 to its edge x = L0). At t = 0.15 s (the column settled) the
front wall (a kinematic box) is taken away: the grains run off the shelf's edge into a catch
below and what stays on the shelf is a wedge from the edge up to the back wall -- the
"discharge" (or "drained") angle of repose, not the poured one. The same material for the
grains, the walls and the shelf.

The angle: the top surface is the highest sphere top (z + r) in each column of width d along x,
a least-squares line is fitted to it over the middle of the slope (x from 0.25 L0 to
0.85 L0: away from the edge's rounding and the back wall), angle = atan(-slope). A heap that
ran off entirely (nothing left above one layer) reads 0.

Rolling friction: ours (``material.rolling_friction``, EPSD) caps the rolling moment at
mu_r R* F_n, dimensionless; Zhou et al. write the rolling moment as mu_r' |F_n| with mu_r' a
length (mm). The same moment for equal spheres (R* = d/4): mu_r' = mu_r R* = mu_r d / 4, so
mu_r' / d = mu_r / 4 (sphere-wall contacts: R* = d/2, mu_r' / d = mu_r / 2).

The time-step check does not use the drained wedge (it keeps draining off the shelf's edge, so
it is never at rest and one run is one chaotic trajectory). It uses a heap that comes to rest:
a column (SLUMP: 12 d wide, 18 d tall, the same slot and material) against the back wall, on a
floor that runs on to an end wall SLUMP_RUN column widths away; the front gate goes at 0.15 s,
the column slumps, and the run stops once every sphere of the heap (from the back wall to 2 d
past its toe) is below 1 cm/s. The angle: a line through the top surface's columns from the
crest out to the toe whose tops are within SLUMP_BAND of the heap's height. It runs at DT and
DT / 4 (and DT / 8: see DT_FACTORS) with DT_SEEDS (world.seed: a different lattice jitter each),
and the means are compared with DT's (goal: < 1 degree) and with the seeds' scatter.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from .sweep import header, publish, start

D = 0.01  # sphere diameter, m
R = D / 2
RHO = 2500.0
K_N = 1.0e4
E_REST = 0.3
G = 9.81
THICK = 4  # slot thickness, diameters
L0 = 20  # shelf length (column width), diameters
H0 = 24  # column height, diameters
DT = 2.0e-4
RELEASE_T = 0.15  # s: the column settles, then the front wall goes
LAST_CHECKS = 5
FIT = (0.25, 0.85)  # the fitted part of the slope, fractions of L0 from the back wall

# (mu_s, mu_r): the sliding sweep at mu_r 0.05 and the rolling sweep at mu_s 0.4
CASES = [(0.2, 0.05), (0.4, 0.05), (0.6, 0.05), (0.4, 0.0), (0.4, 0.1)]
# The dt check: a slumped column that comes to rest, at DT and DT / 4, one run per seed
DT_CASE = (0.4, 0.05)
DT_SEEDS = (0, 1, 2)
# DT runs 2 automatic substeps per step (of 1e-4 s) and DT / 4 one: the integrator's own step
# differs by 2 only, so DT / 8 (its step a quarter of DT's substep) runs as well
DT_FACTORS = (1, 4, 8)
SLUMP = {"l0": 12, "h0": 18}  # the column, diameters
SLUMP_RUN = 5  # the floor, back wall to end wall, in column widths
SLUMP_BAND = (0.2, 0.8)  # the fitted part of the flank: tops within these fractions of the height
SLUMP_T = 3.0  # s after the release at most
STILL_V = 1e-2  # m/s: the heap is at rest when its fastest sphere is slower


def column_in_slot(mu_s: float, mu_r: float, dt: float, thick: int, l0: int, h0: int, seed: int,
                   far: float, drop: float) -> dict:
    """A column l0 x h0 (d) in the slot against the back wall x = 0, behind a kinematic gate at
    its front; the far wall ``far`` column widths out, the bottom plane ``drop`` (m) below z = 0."""
    w, l, h = thick * D, l0 * D, h0 * D  # noqa: E741
    return {
        "world": {"dt": dt, "gravity": [0.0, 0.0, -G], "seed": seed},
        "material": {"friction": mu_s, "rolling_friction": mu_r, "restitution": E_REST,
                     "stiffness": K_N, "density": RHO},
        "particles": [{"block": {"lower": [0.0, 0.0, 0.0], "upper": [l, w, h], "radius": R,
                                 "spacing": 1.02 * D, "jitter": 0.1}}],
        "planes": [{"normal": [0.0, 1.0, 0.0], "offset": 0.0},     # front/back walls of the slot
                   {"normal": [0.0, -1.0, 0.0], "offset": w},
                   {"normal": [1.0, 0.0, 0.0], "offset": 0.0},     # the back wall, x = 0
                   {"normal": [-1.0, 0.0, 0.0], "offset": far * l},
                   {"normal": [0.0, 0.0, 1.0], "offset": drop}],
        "colliders": [
            {"name": "gate", "shape": {"box": {"size": [2 * D, w + 4 * D, h + 4 * D]}},
             "position": [l + D, w / 2, h / 2], "mode": "kinematic"},
        ],
    }


def scene(mu_s: float, mu_r: float, dt: float = DT, *, thick: int = THICK, l0: int = L0, h0: int = H0,
          seed: int = 0) -> dict:
    """The column on a shelf l0 d long; what runs off its edge falls into a catch 20 d below."""
    s = column_in_slot(mu_s, mu_r, dt, thick, l0, h0, seed, far=6, drop=20 * D)
    s["colliders"].insert(0, {"name": "shelf", "shape": {"box": {"size": [l0 * D, thick * D + 4 * D, 2 * D]}},
                              "position": [l0 * D / 2, thick * D / 2, -D], "mode": "static"})
    return s


def surface(x: np.ndarray, z: np.ndarray, l0: int = L0) -> tuple[np.ndarray, np.ndarray]:
    """(column centres, top height) over the shelf, columns of width d; top = the highest z + r
    in the column, 0 for an empty one."""
    edges = np.arange(l0 + 1) * D
    top = np.zeros(l0)
    on = (x >= 0) & (x < l0 * D) & (z > -R)
    idx = np.minimum((x[on] / D).astype(int), l0 - 1)
    np.maximum.at(top, idx, z[on] + R)
    return 0.5 * (edges[:-1] + edges[1:]), top


def repose_angle(x: np.ndarray, z: np.ndarray, l0: int = L0) -> dict:
    """Angle (degrees) of a line fitted to the top surface over FIT of the shelf; 0 when at most
    one layer is left over the fitted part."""
    xc, top = surface(x, z, l0)
    sel = (xc >= FIT[0] * l0 * D) & (xc <= FIT[1] * l0 * D)
    if top[sel].max() <= 1.5 * D:
        return {"angle": 0.0, "resid": 0.0, "xc": xc, "top": top, "fit": (0.0, float(top[sel].mean()))}
    a, b = np.polyfit(xc[sel], top[sel], 1)
    resid = float(np.sqrt(np.mean((top[sel] - (a * xc[sel] + b)) ** 2)))
    return {"angle": math.degrees(math.atan(max(-a, 0.0))), "resid": resid, "xc": xc, "top": top,
            "fit": (float(a), float(b))}


def run_heap(mu_s: float, mu_r: float, dt: float = DT, device: str = "cpu", *, thick: int = THICK,
             l0: int = L0, h0: int = H0, t_max: float = 4.0, seed: int = 0) -> dict:
    """Build, release, run until the wedge on the shelf is still (its fastest sphere < 1 cm/s,
    checked every 0.05 s from 1 s after the release) or t_max. The angle is the median of the
    last LAST_CHECKS angles measured at the checks (an avalanche still running off the edge moves
    the surface by a grain or so); ``spread``: their range."""
    from impetus_ros.physics import World
    t0 = time.perf_counter()
    w = World.from_scene(scene(mu_s, mu_r, dt, thick=thick, l0=l0, h0=h0, seed=seed), device=device)
    chunk = max(1, int(round(0.05 / dt)))
    w.step(int(round(RELEASE_T / dt)))
    w.set_collider_pose("gate", [l0 * D + D, thick * D / 2, 10.0], velocity=[0.0, 0.0, 0.0],
                        angular_velocity=[0.0, 0.0, 0.0])
    t_release, still, angles = w.time, False, []
    while w.time < t_max - 1e-9:
        w.step(chunk)
        if w.time - t_release < 1.0 - 1e-9:
            continue
        x, v = w.positions().astype(np.float64), w.velocities().astype(np.float64)
        angles.append(repose_angle(x[:, 0], x[:, 2], l0)["angle"])
        on = (x[:, 2] > -R) & (x[:, 0] < l0 * D)
        if not on.any() or np.linalg.norm(v[on], axis=1).max() < 1e-2:
            still = True
            break
    x = w.positions().astype(np.float64)
    res = repose_angle(x[:, 0], x[:, 2], l0)
    last = angles[-LAST_CHECKS:]
    res.update(angle_final=res["angle"], angle=float(np.median(last)), spread=float(np.ptp(last)),
               mu_s=mu_s, mu_r=mu_r, dt=dt, n=w.count,
               left=int(((x[:, 2] > -R) & (x[:, 0] < l0 * D)).sum()), t_end=w.time, still=still,
               wall_s=time.perf_counter() - t0, x=x)
    return res


def slump_scene(mu_s: float, mu_r: float, dt: float = DT, *, thick: int = THICK, l0: int = SLUMP["l0"],
                h0: int = SLUMP["h0"], run: int = SLUMP_RUN, seed: int = 0) -> dict:
    """The column on a floor z = 0 that runs to an end wall at x = run * l0."""
    return column_in_slot(mu_s, mu_r, dt, thick, l0, h0, seed, far=run, drop=0.0)


def flank_angle(x: np.ndarray, z: np.ndarray, ncols: int, band=SLUMP_BAND) -> dict:
    """Angle (degrees) of a line through the top surface (columns of width d from x = 0) from
    the crest out to the toe (the first column past the crest below band[0] of the height),
    over the columns whose tops are within ``band`` of the height; nan with fewer than 4."""
    xc, top = surface(x, z, ncols)
    h = float(top.max())
    crest = int(np.argmax(top))
    toe = crest
    while toe < ncols and top[toe] >= band[0] * h:
        toe += 1
    idx = np.arange(ncols)
    sel = (idx >= crest) & (idx < toe) & (top <= band[1] * h)
    out = {"xc": xc, "top": top, "height": h, "toe": toe, "cols": int(sel.sum()), "sel": sel}
    if sel.sum() < 4:
        return {**out, "angle": math.nan, "resid": math.nan, "fit": (0.0, 0.0)}
    a, b = np.polyfit(xc[sel], top[sel], 1)
    resid = float(np.sqrt(np.mean((top[sel] - (a * xc[sel] + b)) ** 2)))
    return {**out, "angle": math.degrees(math.atan(max(-a, 0.0))), "resid": resid, "fit": (float(a), float(b))}


def run_slump(mu_s: float, mu_r: float, dt: float = DT, device: str = "cpu", *, thick: int = THICK,
              l0: int = SLUMP["l0"], h0: int = SLUMP["h0"], run: int = SLUMP_RUN, t_max: float = SLUMP_T,
              seed: int = 0) -> dict:
    """Build, release, step in 0.05 s calls (the same cadence at every dt) until every sphere of
    the heap (x up to 2 d past its toe) is slower than STILL_V (checked from 0.3 s after the
    release) or t_max after the release; the angle of the final state (flank_angle)."""
    from impetus_ros.physics import World
    t0 = time.perf_counter()
    w = World.from_scene(slump_scene(mu_s, mu_r, dt, thick=thick, l0=l0, h0=h0, run=run, seed=seed),
                         device=device)
    ncols = run * l0
    chunk = max(1, int(round(0.05 / dt)))
    w.step(int(round(RELEASE_T / dt)))
    w.set_collider_pose("gate", [l0 * D + D, thick * D / 2, 10.0], velocity=[0.0, 0.0, 0.0],
                        angular_velocity=[0.0, 0.0, 0.0])
    t_release, still, substeps = w.time, False, set()
    while w.time - t_release < t_max - 1e-9:
        w.step(chunk)
        substeps.add(int(w.substeps))
        if w.time - t_release < 0.3 - 1e-9:
            continue
        x, v = w.positions().astype(np.float64), w.velocities().astype(np.float64)
        toe = flank_angle(x[:, 0], x[:, 2], ncols)["toe"]
        heap = x[:, 0] < (toe + 2) * D
        v_max = float(np.linalg.norm(v[heap], axis=1).max()) if heap.any() else 0.0
        if v_max < STILL_V:
            still = True
            break
    x = w.positions().astype(np.float64)
    res = flank_angle(x[:, 0], x[:, 2], ncols)
    res.update(mu_s=mu_s, mu_r=mu_r, dt=dt, seed=seed, n=w.count, still=still, v_max=v_max,
               t_settle=w.time - t_release, substeps=sorted(substeps), base_substeps=int(w.base_substeps),
               runout=int((x[:, 0] >= (res["toe"] + 2) * D).sum()), wall_s=time.perf_counter() - t0)
    return res


def dt_summary(runs: list) -> dict:
    """Per dt: the seeds' angles, mean, sample standard deviation and range; per smaller dt, its
    comparison with the largest: |difference of the means|, the seeds' scatter (the larger of the
    two sample standard deviations), the standard error of the difference, the verdicts."""
    by = {}
    for r in runs:
        by.setdefault(r["dt"], []).append(r)
    dts = sorted(by, reverse=True)
    stat = {}
    for dt in dts:
        a = np.array([r["angle"] for r in by[dt]])
        stat[dt] = {"angles": a, "n": len(a), "mean": float(a.mean()),
                    "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0,
                    "range": float(np.ptp(a)), "still": all(r["still"] for r in by[dt])}
    base = stat[dts[0]]
    pairs = {}
    for dt in dts[1:]:
        o = stat[dt]
        diff = abs(base["mean"] - o["mean"])
        scatter = max(base["std"], o["std"])
        pairs[dt] = {"diff": diff, "scatter": scatter,
                     "sem": math.sqrt(base["std"] ** 2 / base["n"] + o["std"] ** 2 / o["n"]),
                     "under_1": diff < 1.0, "under_scatter": diff < scatter}
    return {"dts": dts, "stat": stat, "pairs": pairs}


def report(rows: list, dtc: dict, runs: list, device: str, command: str, total_s: float, quick: bool,
           sweep_s: float, dt_s: float) -> str:
    lines = [
        header(device, command), "",
        "# Angle of repose against sliding and rolling friction",
        "",
        "After Zhou, Xu, Yu & Zulli, Phys. Rev. E 64, 021301 (2001) and Powder Technol. 125:45 (2002) "
        "(heaps of monosized spheres between two parallel walls; their 2001 abstract: the angle rises with "
        "the sliding and the rolling friction coefficients and falls with the particle size and the "
        "container thickness). Only that trend is compared here: a closed-form correlation of their angles "
        "(Zhou et al. 2002) that an earlier version of this page quoted from memory could not be checked "
        "against the paper (the search corpora here hold its abstract and reviews' front matter, not the "
        "fit), so it is not shown.",
        "",
        f"Heap: a quasi-2D slot {THICK} d thick (two frictional planes), a column {L0} d wide and {H0} d "
        f"tall on a shelf ({rows[0]['n']} spheres, d = {D * 1e3:g} mm, {RHO:g} kg/m³, linear law "
        f"k_n {K_N:g} N/m, k_t 2/7 k_n, e {E_REST}); the front wall is removed at {RELEASE_T} s and the "
        "grains run off the shelf's edge; the wedge left on the shelf (discharge angle) is measured once "
        "its fastest sphere on the shelf is below 1 cm/s or at t = 4 s (the median of the angles at the "
        "last 5 checks, 0.05 s apart). Angle: a least-squares line through the highest sphere "
        f"top of each d-wide column over x = {FIT[0]:g}–{FIT[1]:g} L0 from the back wall. One run "
        "(seed 0) per row, dt "
        f"{DT:g} s.",
        "",
        "Zhou's rolling friction is a length mu_r' (M_r = mu_r' |F_n|); ours is dimensionless "
        "(M_r ≤ mu_r R* F_n), so mu_r' = mu_r R*: mu_r'/d = mu_r/4 between spheres, mu_r/2 at a wall.",
        "",
        "| mu_s | mu_r (ours) | mu_r'/d (Zhou) | dt (s) | angle (°) | fit rms (d) | spheres left | "
        "still | last-5 spread (°) | wall (s) |",
        "|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['mu_s']:g} | {r['mu_r']:g} | {r['mu_r'] / 4:.4g} | {r['dt']:.2g} | {r['angle']:.1f} | "
            f"{r['resid'] / D:.2f} | {r['left']} | {'yes' if r['still'] else 'no (t_max)'} | {r['spread']:.1f} | "
            f"{r['wall_s']:.1f} |")
    sl = sorted([r for r in rows if r["mu_r"] == 0.05], key=lambda r: r["mu_s"])
    rl = sorted([r for r in rows if r["mu_s"] == 0.4], key=lambda r: r["mu_r"])
    seq = lambda rs: " < ".join(f"{r['angle']:.1f}" for r in rs)  # noqa: E731
    up = lambda rs: all(p["angle"] < q["angle"] for p, q in zip(rs, rs[1:]))  # noqa: E731
    still = sum(r["still"] for r in rows)
    lines += [
        "",
        f"{still} of {len(rows)} wedges came to rest by t = 4 s" + (
            "." if still == len(rows) else
            " (in the others avalanches still run off the shelf's edge: their angle is that of a slowly "
            "draining wedge, one trajectory each, which is why the dt check below uses another heap)."),
        "",
        "## Goals",
        "",
        f"- rises with mu_s (mu_r 0.05): {seq(sl)} ° — {'yes' if up(sl) else 'no'}.",
        f"- rises with mu_r (mu_s 0.4): {seq(rl)} ° — {'yes' if up(rl) else 'no'}.",
    ]
    dts = dtc["dts"]
    a_dt, b_dt = dts[0], dts[1]
    sa, sb, pb = dtc["stat"][a_dt], dtc["stat"][b_dt], dtc["pairs"][b_dt]
    n0 = runs[0]
    subs = lambda dt: "/".join(  # noqa: E731
        str(s) for s in sorted({s for r in runs if r["dt"] == dt for s in r["substeps"]}))
    yn = lambda b: "yes" if b else "no"  # noqa: E731
    lines += [
        f"- dt (a heap at rest, {sa['n']} seeds per dt, below): mean ± sample std {sa['mean']:.1f} ± "
        f"{sa['std']:.1f}° at dt {a_dt:.2g} s, {sb['mean']:.1f} ± {sb['std']:.1f}° at {b_dt:.2g} s: |Δ mean| = "
        f"{pb['diff']:.2f}° (goal < 1°) — {yn(pb['under_1'])}; below the seeds' scatter (the larger sample "
        f"standard deviation, {pb['scatter']:.2f}°) — {yn(pb['under_scatter'])}.",
    ]
    for dt in dts[2:]:
        s_, p_ = dtc["stat"][dt], dtc["pairs"][dt]
        lines.append(
            f"- dt / {a_dt / dt:.0f} as well (for the substeps: see below): "
            f"{s_['mean']:.1f} ± {s_['std']:.1f}° at {dt:.2g} s: |Δ mean| from dt {a_dt:.2g} s = {p_['diff']:.2f}° "
            f"(< 1°: {yn(p_['under_1'])}; below the scatter {p_['scatter']:.2f}°: {yn(p_['under_scatter'])}).")
    lines += [
        "",
        "## Time step: a slumped column at rest",
        "",
        f"The drained wedge above never comes to rest, so the dt check uses a heap that does: a column "
        f"{SLUMP['l0']} d wide and {SLUMP['h0']} d tall ({n0['n']} spheres; fewer than the wedge's, to keep "
        f"{len(runs)} runs on 2 CPU cores within minutes) in the same {THICK} d slot, material and "
        f"law, mu_s {DT_CASE[0]}, mu_r {DT_CASE[1]}, at dt "
        f"{', '.join(f'{dt:.2g}' for dt in dts)} s, against the back wall on a floor running "
        f"{SLUMP_RUN * SLUMP['l0']} d to an end wall; the gate goes at {RELEASE_T} s and the column slumps. "
        f"Steps in 0.05 s calls at every dt; stopped once every sphere of the heap (the back wall to 2 d past "
        f"its toe) is below {STILL_V * 100:g} cm/s, else {SLUMP_T:g} s after the release. Angle of the final "
        f"state: a line through the top surface's d-wide columns from the crest to the toe whose tops are "
        f"within {SLUMP_BAND[0]:g}–{SLUMP_BAND[1]:g} of the heap's height. Seeds: world.seed, i.e. a "
        "different lattice jitter (0.1 r) each. This slump-deposit angle is not the drained wedge's angle "
        "(the column's inertia spreads it lower); it is the quantity whose dt dependence is checked.",
        "",
        "| dt (s) | substeps per step | seed | angle (°) | fit rms (d) | flank columns | height (d) | at rest | "
        "settled after (s) | spheres past the toe | wall (s) |",
        "|---:|---|---:|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in runs:
        lines.append(
            f"| {r['dt']:.2g} | {'/'.join(map(str, r['substeps']))} | {r['seed']} | {r['angle']:.2f} | "
            f"{r['resid'] / D:.2f} | {r['cols']} | {r['height'] / D:.1f} | "
            f"{'yes' if r['still'] else 'no (t_max)'} | {r['t_settle']:.2f} | {r['runout']} | {r['wall_s']:.1f} |")
    lines += [
        "",
        "| dt (s) | angles (°) | mean (°) | sample std (°) | range (°) |",
        "|---:|---|---:|---:|---:|",
    ]
    for dt in dts:
        s_ = dtc["stat"][dt]
        lines.append(f"| {dt:.2g} | {', '.join(f'{v:.2f}' for v in s_['angles'])} | {s_['mean']:.2f} | "
                     f"{s_['std']:.2f} | {s_['range']:.2f} |")
    lines += [
        "",
        "| against dt " + f"{a_dt:.2g} s | |Δ mean| (°) | seeds' scatter (°) | std error of Δ (°) | < 1° | "
        "< scatter |",
        "|---:|---:|---:|---:|---|---|",
    ]
    for dt in dts[1:]:
        p_ = dtc["pairs"][dt]
        lines.append(f"| dt {dt:.2g} s | {p_['diff']:.2f} | {p_['scatter']:.2f} | {p_['sem']:.2f} | "
                     f"{yn(p_['under_1'])} | {yn(p_['under_scatter'])} |")
    lines += [
        "",
        "Seeds' scatter: the larger of the two dt's sample standard deviations; standard error of Δ: "
        "sqrt(s1²/n1 + s2²/n2). The automatic substeps (the stable step of the stiffest contact, and a "
        "closing-speed limit) ran " + ", ".join(f"{subs(dt)} per step at dt {dt:.2g} s" for dt in dts)
        + ": the integrator's own step is dt / substeps, so dt / 4 halves it and dt / 8 quarters it. "
        f"With {sa['n']} seeds per dt the scatter itself is known only roughly.",
        "",
        f"Total wall time {total_s:.0f} s (the sweep {sweep_s:.0f} s, the dt check {dt_s:.0f} s)"
        + (" (--quick: the sweeps' ends and the dt check)." if quick else "."),
        "",
    ]
    return "\n".join(lines)


def plot(rows: list, runs: list, dtc: dict, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 4, figsize=(21, 4.6))
    for mu_r, c in ((0.0, "C2"), (0.05, "C0"), (0.1, "C3")):
        sel = sorted([r for r in rows if r["mu_r"] == mu_r], key=lambda r: r["mu_s"])
        if sel:
            ax[0].plot([r["mu_s"] for r in sel], [r["angle"] for r in sel], c + "o-", label=f"ours, mu_r {mu_r:g}")
    ax[0].set(xlabel="sliding friction mu_s", ylabel="angle of repose (°)", title="drained wedge against mu_s")
    sel = sorted([r for r in rows if r["mu_s"] == 0.4], key=lambda r: r["mu_r"])
    ax[1].plot([r["mu_r"] for r in sel], [r["angle"] for r in sel], "C0o-", label="ours, mu_s 0.4")
    ax[1].set(xlabel="rolling friction mu_r (ours; Zhou's mu_r'/d = mu_r/4)", ylabel="angle (°)",
              title="drained wedge against mu_r")
    for r, c in zip(rows, ("C0", "C1", "C2", "C3", "C4", "C5")):
        a, b = r["fit"]
        ax[2].plot(r["xc"] / D, r["top"] / D, c + ".-", lw=0.6, label=f"mu_s {r['mu_s']:g}, mu_r {r['mu_r']:g}")
        xs = np.array(FIT) * L0 * D
        ax[2].plot(xs / D, (a * xs + b) / D, c + "-", lw=2)
    ax[2].set(xlabel="x (d), back wall at 0", ylabel="top surface (d)", title="wedges left on the shelf")
    dts = dtc["dts"]
    a_dt, b_dt = dts[0], dts[1]
    for r in runs:
        c = f"C{r['seed']}"
        ls = ("-", "--", ":")[min(dts.index(r["dt"]), 2)]
        n = int(min(r["toe"] + 4, len(r["xc"])))
        ax[3].plot(r["xc"][:n] / D, r["top"][:n] / D, c + ls, lw=0.8,
                   label=f"dt {r['dt']:.2g}, seed {r['seed']}: {r['angle']:.1f}°")
        if np.isfinite(r["angle"]):
            xs = r["xc"][r["sel"]]
            ax[3].plot(xs / D, (r["fit"][0] * xs + r["fit"][1]) / D, c + ls, lw=2)
    sa, sb = dtc["stat"][a_dt], dtc["stat"][b_dt]
    ax[3].set(xlabel="x (d), back wall at 0", ylabel="top surface (d)",
              title=f"dt check, slumped column at rest: {sa['mean']:.1f}±{sa['std']:.1f}° (dt {a_dt:.2g}) vs "
                    f"{sb['mean']:.1f}±{sb['std']:.1f}° (dt {b_dt:.2g})")
    ax[3].title.set_fontsize(9)
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run_dt_check(device: str = "cpu", seeds=DT_SEEDS, factors=DT_FACTORS, **kw) -> tuple[list, dict]:
    """DT_CASE's slumped column at DT / f for f in ``factors``, one run per seed; (runs, dt_summary)."""
    runs = []
    for dt in (DT / f for f in factors):
        for seed in seeds:
            runs.append(run_slump(*DT_CASE, dt, device, seed=seed, **kw))
            r = runs[-1]
            print(f"slump dt {dt:g} seed {seed}: {r['angle']:.2f} deg, still {r['still']} after "
                  f"{r['t_settle']:.2f} s, substeps {r['substeps']} ({r['wall_s']:.0f} s)", flush=True)
    return runs, dt_summary(runs)


def main(argv=None) -> int:
    sw = start("impetus_ros.bench.validation.heaps", __doc__.split("\n\n")[0],
               "the sweeps' ends and the dt check only", "heaps", argv)
    args = sw.args
    cases = CASES if not args.quick else [(0.2, 0.05), (0.4, 0.05), (0.6, 0.05), (0.4, 0.0)]
    t0 = time.perf_counter()
    rows = []
    for mu_s, mu_r in cases:
        rows.append(run_heap(mu_s, mu_r, DT, args.device))
        print(f"mu_s {mu_s:g} mu_r {mu_r:g} dt {DT:g}: {rows[-1]['angle']:.1f} deg ({rows[-1]['wall_s']:.0f} s)",
              flush=True)
    sweep_s = time.perf_counter() - t0
    runs, dtc = run_dt_check(args.device)
    total = time.perf_counter() - t0
    text = report(rows, dtc, runs, sw.device, sw.command, total, args.quick, sweep_s, total - sweep_s)
    publish(sw, text, lambda png: plot(rows, runs, dtc, png))
    return 0

if __name__ == "__main__":
    sys.exit(main())
