"""A flat-bottomed quasi-2D silo discharging through a slot: Beverloo's law and the fill height.

    python -m impetus_ros.bench.validation.hopper [--quick] [--device cpu|cuda] [--out DIR]

Beverloo, Leniger & van de Velde, "The flow of granular solids through orifices", Chem. Eng.
Sci. 15:260 (1961): through a circular orifice W = C rho_b sqrt(g) (D - k d)^(5/2), C ~ 0.58,
k ~ 1.4-2.9 (Nedderman, "Statics and kinematics of granular materials", 1992, gives C 0.58,
k ~ 1.5 as typical). Through a slot of length L >> D the same reasoning gives
W = C' rho_b sqrt(g) L (D - k d)^(3/2) (Nedderman quotes C' ~ 1.03 for rectangular outlets, with
(L - k d) for L); a quasi-2D silo (Mankoc et al., Granular Matter 9:407 (2007), "The flow rate of
granular materials through an orifice", 2D and 3D) follows the 3/2 power. The rate of a silo does
not depend on the head once the fill is higher than ~2.5 D (Janssen's saturation; ibid.).

The silo here (CPU-small): a slot between two frictional planes THICK = 4 d apart (y), side walls
(static boxes) SILO = 20 d apart (x), a floor of two static boxes leaving a slot of width D
across the whole thickness (so L = 4 d), shut by a kinematic gate until the fill (a jittered
lattice block, ~2,200 spheres, d 10 mm, 2500 kg/m^3, linear law k_n 1e4 N/m, e 0.3, mu_s 0.5,
mu_r 0.05) has settled for 0.4 s. The grains fall 30 d into a wide catch. Discharged mass: the
spheres below the floor (z < -1.5 d), sampled every 0.02 s; the rate W: a least-squares line
through it while 10% to 50% of the fill has gone (the head stays above 2.5 D). A silo that stops
(no sphere out for JAM_T = 0.5 s, at least 1 s after the opening, before 50% of the fill is out)
is jammed: its mean rate since the opening is only a lower bound of a flowing rate, so it is
listed but left out of the fit. C and k: a line through W^(2/3) against D of the free-flowing
rows (W^(2/3) = (C rho_b sqrt(g) L)^(2/3) (D - k d)). rho_b: the settled fill's mass per volume
in its lower half.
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
MU_S, MU_R = 0.5, 0.05
G = 9.81
THICK = 4  # slot thickness = orifice length, diameters
SILO = 20  # silo width, diameters
FILL = 40  # fill height (of the lattice block), diameters
DT = 2.0e-4
SETTLE_T = 0.4
SAMPLE_T = 0.02
WINDOW = (0.1, 0.5)  # fractions of the fill discharged between which W is fitted
JAM_T = 0.5  # s without a sphere out (before WINDOW[1] of the fill is out): jammed
ORIFICES = (3, 4, 5, 6)  # D / d
JANSSEN = (4, 20)  # the same orifice at a lower fill (D/d, fill/d)
# literature: 3D circular (Beverloo 1961; Nedderman 1992) and slot (Nedderman 1992)
LIT_C3, LIT_K = 0.58, (1.4, 2.9)
LIT_C_SLOT = 1.03


def scene(orifice: float, fill: int = FILL, dt: float = DT, *, thick: int = THICK, silo: int = SILO,
          mu_s: float = MU_S, mu_r: float = MU_R, seed: int = 0) -> dict:
    """A silo ``silo`` d wide, ``thick`` d thick, filled ``fill`` d high; slot ``orifice`` d wide."""
    w, half, hole = thick * D, silo * D / 2, orifice * D / 2
    depth = w + 4 * D  # the boxes reach past the slot's walls
    wall_h = (fill + 10) * D
    floor_len = half - hole + 2 * D
    return {
        "world": {"dt": dt, "gravity": [0.0, 0.0, -G], "seed": seed},
        "material": {"friction": mu_s, "rolling_friction": mu_r, "restitution": E_REST,
                     "stiffness": K_N, "density": RHO},
        "particles": [{"block": {"lower": [-half, 0.0, 0.0], "upper": [half, w, fill * D],
                                 "radius": R, "spacing": 1.02 * D, "jitter": 0.1}}],
        "planes": [{"normal": [0.0, 1.0, 0.0], "offset": 0.0},
                   {"normal": [0.0, -1.0, 0.0], "offset": w},
                   {"normal": [0.0, 0.0, 1.0], "offset": 30 * D},  # the catch
                   {"normal": [1.0, 0.0, 0.0], "offset": 8 * half},
                   {"normal": [-1.0, 0.0, 0.0], "offset": 8 * half}],
        "colliders": [
            {"name": "left_wall", "shape": {"box": {"size": [2 * D, depth, wall_h]}},
             "position": [-half - D, w / 2, wall_h / 2 - 2 * D], "mode": "static"},
            {"name": "right_wall", "shape": {"box": {"size": [2 * D, depth, wall_h]}},
             "position": [half + D, w / 2, wall_h / 2 - 2 * D], "mode": "static"},
            {"name": "left_floor", "shape": {"box": {"size": [floor_len, depth, D]}},
             "position": [-hole - floor_len / 2, w / 2, -D / 2], "mode": "static"},
            {"name": "right_floor", "shape": {"box": {"size": [floor_len, depth, D]}},
             "position": [hole + floor_len / 2, w / 2, -D / 2], "mode": "static"},
            {"name": "gate", "shape": {"box": {"size": [2 * hole + 2 * D, depth, D]}},
             "position": [0.0, w / 2, -D / 2], "mode": "kinematic"},
        ],
    }


def bulk_density(x: np.ndarray, mass: float, silo: int = SILO, thick: int = THICK) -> float:
    """Mass per volume of the settled fill between 2 d and half its height."""
    top = np.percentile(x[:, 2], 99) + R
    lo, hi = 2 * D, 0.5 * top
    n = ((x[:, 2] >= lo) & (x[:, 2] < hi)).sum()
    return float(n * mass / (silo * D * thick * D * (hi - lo)))


def run_silo(orifice: float, fill: int = FILL, dt: float = DT, device: str = "cpu", *,
             thick: int = THICK, silo: int = SILO, mu_s: float = MU_S, mu_r: float = MU_R,
             window=WINDOW, t_max: float = 6.0, seed: int = 0) -> dict:
    """Settle, open, sample the discharged mass until ``window[1]`` of the fill is out (+0.1 s)
    or ``t_max`` s after opening; W from a line through the samples inside ``window``. A silo
    that stopped (no sphere out over the last JAM_T s, at least 1 s after the opening, less than
    ``window[1]`` out) is ``jammed``: its W is the mean rate since the opening (a lower bound),
    ``t_jam`` the time of its last discharge since the opening."""
    from impetus_ros.physics import World
    t0 = time.perf_counter()
    w = World.from_scene(scene(orifice, fill, dt, thick=thick, silo=silo, mu_s=mu_s, mu_r=mu_r, seed=seed),
                         device=device)
    m = float(w.mass[0])
    w.step(int(round(SETTLE_T / dt)))
    x = w.positions().astype(np.float64)
    rho_b = bulk_density(x, m, silo, thick)
    head = float(np.percentile(x[:, 2], 99) + R)
    w.set_collider_pose("gate", [0.0, thick * D / 2, 10.0], velocity=[0.0, 0.0, 0.0],
                        angular_velocity=[0.0, 0.0, 0.0])
    t_open, n = w.time, w.count
    chunk = max(1, int(round(SAMPLE_T / dt)))
    ts, out = [0.0], [0]
    jammed = False
    while w.time - t_open < t_max - 1e-9:
        w.step(chunk)
        ts.append(w.time - t_open)
        out.append(int((w.positions()[:, 2] < -1.5 * D).sum()))
        if out[-1] >= window[1] * n and ts[-1] - ts[int(np.searchsorted(out, window[1] * n))] >= 0.1:
            break
        k = int(round(JAM_T / SAMPLE_T))
        if len(out) > k and out[-1] == out[-1 - k] and out[-1] < window[1] * n and ts[-1] > 1.0:
            jammed = True
            break
    ts, mass_out = np.array(ts), np.array(out, float) * m
    sel = (mass_out >= window[0] * n * m) & (mass_out <= window[1] * n * m)
    if not jammed and sel.sum() >= 3:
        rate = float(np.polyfit(ts[sel], mass_out[sel], 1)[0])
    else:
        rate = float(mass_out[-1] / ts[-1])
    t_jam = float(ts[int(np.searchsorted(out, out[-1]))]) if jammed else None
    return {"orifice": orifice, "fill": fill, "dt": dt, "n": n, "rate": rate, "jammed": jammed, "t_jam": t_jam,
            "rho_b": rho_b, "head": head, "t": ts, "mass": mass_out, "fit": sel,
            "out_frac": float(out[-1] / n), "wall_s": time.perf_counter() - t0, "sim_s": float(w.time)}


def fit_beverloo(rows: list, thick: int = THICK) -> dict:
    """C, k of W = C rho_b sqrt(g) L (D - k d)^(3/2) by a line through W^(2/3) against D, over
    the rows that did not jam (a jammed row's rate is a lower bound); ``pred`` for every row."""
    free = [r for r in rows if not r["jammed"]]
    if len(free) < 2:
        raise ValueError(f"Beverloo fit: {len(free)} free-flowing rows, need 2")
    rows_all, rows = rows, free
    dd = np.array([r["orifice"] * D for r in rows])
    y = np.array([r["rate"] for r in rows]) ** (2.0 / 3.0)
    a, b = np.polyfit(dd, y, 1)
    rho_b = float(np.mean([r["rho_b"] for r in rows]))
    c = a ** 1.5 / (rho_b * math.sqrt(G) * thick * D)
    k = -b / a / D
    pred = (c * rho_b * math.sqrt(G) * thick * D) * np.clip(dd - k * D, 0, None) ** 1.5
    rms = float(np.sqrt(np.mean((pred / np.array([r["rate"] for r in rows]) - 1) ** 2)))
    d_all = np.array([r["orifice"] * D for r in rows_all])
    pred_all = (c * rho_b * math.sqrt(G) * thick * D) * np.clip(d_all - k * D, 0, None) ** 1.5
    return {"C": float(c), "k": float(k), "rho_b": rho_b, "pred": pred_all, "rms_rel": rms,
            "fitted": [r["orifice"] for r in rows]}


def report(rows: list, janssen: list, fit: dict, device: str, command: str, total_s: float) -> str:
    lines = [
        header(device, command), "",
        "# Silo discharge through a slot: Beverloo's law",
        "",
        f"A quasi-2D silo {SILO} d wide between two frictional planes {THICK} d apart, a flat floor with a "
        f"slot of width D across the whole thickness (orifice length L = {THICK} d); {rows[0]['n']} spheres, "
        f"d {D * 1e3:g} mm, {RHO:g} kg/m³, linear law k_n {K_N:g} N/m, e {E_REST}, mu_s {MU_S}, mu_r {MU_R} "
        f"(grains, walls and floor alike), dt {DT:g} s. Settled {SETTLE_T} s, then the gate under the slot is "
        "removed. Discharged mass = spheres below the floor, every 0.02 s; W = slope of a least-squares "
        f"line through it while {WINDOW[0]:.0%}–{WINDOW[1]:.0%} of the fill has gone.",
        "",
        "| D/d | fill (d) | head at opening (d) | rho_b (kg/m³) | W (kg/s) | Beverloo fit (kg/s) | jammed | "
        "out at end | in fit | sim (s) | wall (s) |",
        "|---:|---:|---:|---:|---:|---:|---|---:|---|---:|---:|",
    ]

    def jam(r):
        return f"yes, at {r['t_jam']:.2f} s" if r["jammed"] else "no"

    for r, p in zip(rows, fit["pred"]):
        w = f"≥ {r['rate']:.4f}" if r["jammed"] else f"{r['rate']:.4f}"
        lines.append(f"| {r['orifice']:g} | {r['fill']} | {r['head'] / D:.1f} | {r['rho_b']:.0f} | "
                     f"{w} | {p:.4f} | {jam(r)} | {r['out_frac']:.0%} | {'no' if r['jammed'] else 'yes'} | "
                     f"{r['sim_s']:.2f} | {r['wall_s']:.1f} |")
    for r in janssen:
        lines.append(f"| {r['orifice']:g} | {r['fill']} | {r['head'] / D:.1f} | {r['rho_b']:.0f} | "
                     f"{r['rate']:.4f} | – | {jam(r)} | {r['out_frac']:.0%} | no (fill check) | "
                     f"{r['sim_s']:.2f} | {r['wall_s']:.1f} |")
    jammed = [r for r in rows if r["jammed"]]
    c_nedd = fit["C"] * THICK / max(THICK - fit["k"], 1e-9)
    lines += [
        "",
        "## Fit and literature",
        "",
        f"- W^(2/3) against D over the free-flowing rows (D/d = {', '.join(f'{o:g}' for o in fit['fitted'])}): "
        f"**C = {fit['C']:.3f}, k = {fit['k']:.2f}** (W = C rho_b sqrt(g) L (D − k d)^(3/2), "
        f"L = {THICK} d, rho_b = {fit['rho_b']:.0f} kg/m³ the mean of those rows); rms misfit of the fitted rows "
        f"{fit['rms_rel']:.1%}" + (" (3 rows, 2 parameters: a check of the 3/2 form, not a strong one)"
                                   if len(fit["fitted"]) == 3 else "") + ".",
        f"- Literature: k 1.4–2.9 for circular orifices (Beverloo et al. 1961; Nedderman 1992: ~1.5), "
        f"C 0.58 for the 5/2 law of a circular orifice; for a slot Nedderman's form uses (L − k d) for L "
        f"with C' ≈ {LIT_C_SLOT}: ours in that form C' = C L / (L − k d) = {c_nedd:.2f}. A 4 d thick slot "
        "with frictional front and back walls is a quasi-2D silo and L − k d is only a few d, so this "
        "comparison is loose.",
    ]
    for r in jammed:
        lines.append(f"- Jammed, left out of the fit: D = {r['orifice']:g} d stopped {r['t_jam']:.2f} s after the "
                     f"opening with {r['out_frac']:.0%} of the fill out (no sphere out for the next {JAM_T:g} s); "
                     f"its W is the mean rate since the opening, the stopped stretch included: a lower bound "
                     f"(≥). The Beverloo value in its row is the fit's extrapolation, not a fitted point.")
    if janssen:
        base = next((r for r in rows if r["orifice"] == janssen[0]["orifice"]), None)
        if base is not None:
            dv = janssen[0]["rate"] / base["rate"] - 1
            lines.append(f"- Fill height: D = {base['orifice']:g} d, fill {base['fill']} d: W = {base['rate']:.4f} "
                         f"kg/s; fill {janssen[0]['fill']} d: {janssen[0]['rate']:.4f} kg/s ({dv:+.1%}; goal: "
                         f"independent of the head above 2.5 D = {2.5 * base['orifice']:g} d — "
                         f"{'yes' if abs(dv) < 0.1 else 'no'} within 10%).")
    lines += ["", f"Total wall time {total_s:.0f} s.", ""]
    return "\n".join(lines)


def plot(rows: list, janssen: list, fit: dict, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    for r, c in zip(rows + janssen, ("C0", "C1", "C2", "C3", "C4", "C5")):
        lab = f"D = {r['orifice']:g} d, fill {r['fill']} d"
        ax[0].plot(r["t"], r["mass"], c + "-", lw=1, label=lab)
        ax[0].plot(r["t"][r["fit"]], r["mass"][r["fit"]], c + "o", ms=2)
    ax[0].set(xlabel="time since opening (s)", ylabel="discharged mass (kg)",
              title="discharge (dots: the fitted window)")
    dd = np.array([r["orifice"] for r in rows])
    free = [r for r in rows if not r["jammed"]]
    ax[1].plot([r["orifice"] for r in free], [r["rate"] for r in free], "C0o", label="ours (fitted)")
    jam = [r for r in rows if r["jammed"]]
    if jam:
        ax[1].plot([r["orifice"] for r in jam], [r["rate"] for r in jam], "C3x", ms=8,
                   label="ours, jammed (lower bound, not fitted)")
    for r in janssen:
        ax[1].plot(r["orifice"], r["rate"], "C1s", mfc="none", label=f"ours, fill {r['fill']} d")
    xs = np.linspace(max(fit["k"], 0) + 0.01, dd.max() + 0.5, 100)
    ax[1].plot(xs, fit["C"] * fit["rho_b"] * math.sqrt(G) * THICK * D * ((xs - fit["k"]) * D) ** 1.5, "k-", lw=0.8,
               label=f"fit C {fit['C']:.2f}, k {fit['k']:.2f}")
    for k in LIT_K:
        ax[1].plot(xs[xs > k], LIT_C_SLOT * fit["rho_b"] * math.sqrt(G) * (THICK - k) * D
                   * ((xs[xs > k] - k) * D) ** 1.5, "--", lw=0.8, label=f"slot law C' {LIT_C_SLOT}, k {k}")
    ax[1].set(xlabel="slot width D / d", ylabel="W (kg/s)", title="flow rate against the orifice")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    sw = start("impetus_ros.bench.validation.hopper", __doc__.split("\n\n")[0],
               "three orifices, no fill-height check", "hopper", argv)
    args = sw.args
    t0 = time.perf_counter()
    rows = []
    for o in (ORIFICES if not args.quick else ORIFICES[1:]):
        rows.append(run_silo(o, FILL, DT, args.device))
        print(f"D {o} d: W {rows[-1]['rate']:.4f} kg/s ({rows[-1]['wall_s']:.0f} s)", flush=True)
    janssen = [] if args.quick else [run_silo(JANSSEN[0], JANSSEN[1], DT, args.device)]
    fit = fit_beverloo(rows)
    total = time.perf_counter() - t0
    text = report(rows, janssen, fit, sw.device, sw.command, total)
    publish(sw, text, lambda png: plot(rows, janssen, fit, png))
    return 0

if __name__ == "__main__":
    sys.exit(main())
