"""Ours against DEME on the terramechanics scenes: how far apart the force curves are, beside how
far apart two runs of one engine are.

    python -m impetus_ros.bench.peers.terra_compare OURS.json DEME.json [--scatter OTHER.json] [--out DIR]

OURS.json and DEME.json are the files `bench.terramechanics` and `bench.peers.deme_terramechanics`
wrote on one card from one bed (refused otherwise). Measures, each as a mean over its curve:
- plates: p(z) of both engines on one grid of sinkage from FIT_FROM (where Bekker's fit starts) to
  the shallower run's deepest point; the difference is sum |p_ours - p_deme| / sum p_deme, and the
  bias sum (p_ours - p_deme) / sum p_deme (negative: ours bears less);
- wheel: drawbar pull, driving torque and sinkage at each slip both engines ran; the difference is
  mean |ours - deme| / mean |deme| over the slips, and the bias likewise signed.

A granular bed of a few thousand grains is one realisation: the same scene run again on another
device (another rounding, so another grain-by-grain history) gives other curves. --scatter OTHER.json
(ours on the same bed on another device, e.g. results/terramechanics_cpu.json) puts that spread beside
each engine-to-engine difference, measured the same way: a difference inside it is not one the scene
can resolve. The goal column reads the issue's 10%.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..results_files import device_tag
from ..terramechanics import FIT_FROM

GOAL = 0.10  # mean difference over a curve
GRID_POINTS = 200
WHEEL_MEASURES = (("drawbar_pull", "drawbar pull", "N", 1.0), ("torque", "driving torque", "N m", 1.0),
                  ("sinkage", "sinkage", "mm", 1e3))


class Mismatch(ValueError):
    """The two files are not the same scene on the same card."""


def load(path: Path) -> dict:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise Mismatch(f"{path}: not a readable results JSON ({exc})") from None
    for key in ("card", "grains", "dt", "plates", "wheels"):
        if key not in data:
            raise Mismatch(f"{path}: no '{key}' (not a terramechanics results file)")
    return data


def check_same_scene(a: dict, b: dict, names: tuple[str, str], same_card: bool = True):
    if same_card and a["card"] != b["card"]:
        raise Mismatch(f"{names[0]} ran on {a['card']}, {names[1]} on {b['card']}: compare runs of one card")
    for key in ("grains", "dt", "scale"):
        if a.get(key) != b.get(key):
            raise Mismatch(f"{names[0]} has {key} {a.get(key)}, {names[1]} {b.get(key)}: not the same bed")


def curve_difference(z_a, p_a, z_b, p_b) -> tuple[float, float, tuple[float, float]] | None:
    """(mean |a - b| / mean b, mean (a - b) / mean b, (z from, z to)) of two p(z) curves on one
    grid over the sinkage both reached past FIT_FROM; None when they share none."""
    z_a, p_a, z_b, p_b = (np.asarray(v, float) for v in (z_a, p_a, z_b, p_b))
    top = min(z_a.max(), z_b.max())
    if top <= FIT_FROM:
        return None
    grid = np.linspace(FIT_FROM, top, GRID_POINTS)
    a = np.interp(grid, *_increasing(z_a, p_a))
    b = np.interp(grid, *_increasing(z_b, p_b))
    scale = np.abs(b).sum()
    if scale == 0:
        return None
    return float(np.abs(a - b).sum() / scale), float((a - b).sum() / scale), (float(grid[0]), float(top))


def _increasing(z, p):
    order = np.argsort(z, kind="stable")
    return z[order], p[order]


def plate_rows(ours: dict, deme: dict, scatter: dict | None) -> list[dict]:
    rows = []
    by_name = {p["name"]: p for p in deme["plates"]}
    other = {p["name"]: p for p in scatter["plates"]} if scatter else {}
    for p in ours["plates"]:
        d = by_name.get(p["name"])
        if d is None:
            continue
        diff = curve_difference(p["sinkage"], p["pressure"], d["sinkage"], d["pressure"])
        if diff is None:
            continue
        row = {"name": p["name"], "b": p["b"], "diff": diff[0], "bias": diff[1], "span": diff[2], "scatter": None}
        if p["name"] in other:
            s = curve_difference(other[p["name"]]["sinkage"], other[p["name"]]["pressure"], p["sinkage"], p["pressure"])
            row["scatter"] = None if s is None else s[0]
        rows.append(row)
    return rows


def measure_difference(a: list[float], b: list[float]) -> tuple[float, float]:
    """(mean |a - b| / mean |b|, mean (a - b) / mean |b|) over paired points."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.abs(b).mean()
    return float(np.abs(a - b).mean() / scale), float((a - b).mean() / scale)


def wheel_rows(ours: dict, deme: dict, scatter: dict | None) -> tuple[list[float], list[dict]]:
    """The slips both engines ran, and per measure its difference (and the scatter over the slips
    the scatter run shares)."""
    d_at = {round(w["slip"], 6): w for w in deme["wheels"]}
    s_at = {round(w["slip"], 6): w for w in scatter["wheels"]} if scatter else {}
    pairs = [(w, d_at[round(w["slip"], 6)]) for w in ours["wheels"] if round(w["slip"], 6) in d_at]
    slips = [w["slip"] for w, _ in pairs]
    rows = []
    if not pairs:
        return slips, rows
    for key, label, unit, _ in WHEEL_MEASURES:
        diff, bias = measure_difference([w[key] for w, _ in pairs], [d[key] for _, d in pairs])
        shared = [(s_at[round(w["slip"], 6)], w) for w, _ in pairs if round(w["slip"], 6) in s_at]
        spread = measure_difference([s[key] for s, _ in shared], [w[key] for _, w in shared])[0] if shared else None
        rows.append({"key": key, "label": label, "unit": unit, "diff": diff, "bias": bias, "scatter": spread})
    return slips, rows


def verdict(diff: float, scatter: float | None) -> str:
    if diff <= GOAL:
        return "within 10%"
    if scatter is not None and diff <= scatter:
        return "outside 10%, inside the scatter"
    return "outside 10%"


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:+.0f}%" if x < 0 else f"{100 * x:.0f}%"


def report(ours: dict, deme: dict, scatter: dict | None, names: tuple[str, str, str | None]) -> str:
    plates = plate_rows(ours, deme, scatter)
    slips, wheel = wheel_rows(ours, deme, scatter)
    scatter_note = (f"Scatter: ours again on the same bed on {scatter['card']} (`{names[2]}`), against ours on "
                    f"{ours['card']}, measured the same way." if scatter else "No scatter run given.")
    out = [f"# Ours against DEME on the terramechanics scenes, {ours['card']}", "",
           f"From `{names[0]}` and `{names[1]}` ({deme.get('code', 'DEME')}): {ours['grains']:,} grains, "
           f"dt {ours['dt']:g} s, the same bed and scenes. Difference = the mean over the curve of "
           f"|ours - DEME| over DEME's mean; bias = the same signed (negative: ours lower). {scatter_note} "
           f"`python -m impetus_ros.bench.peers.terra_compare` (its docstring has the method).", "",
           "| measure | over | difference | bias | scatter (ours vs ours) | goal ≤ 10% |",
           "|---|---|---:|---:|---:|---|"]
    for r in plates:
        over = f"z {1e3 * r['span'][0]:.0f}–{1e3 * r['span'][1]:.0f} mm"
        out.append(f"| plate pressure, {r['name']} (b {100 * r['b']:g} cm) | {over} | {_pct(r['diff'])} | "
                   f"{_pct(r['bias'])} | {_pct(r['scatter'])} | {verdict(r['diff'], r['scatter'])} |")
    for r in wheel:
        over = "slips " + ", ".join(f"{s:g}" for s in slips)
        out.append(f"| wheel {r['label']} | {over} | {_pct(r['diff'])} | {_pct(r['bias'])} | "
                   f"{_pct(r['scatter'])} | {verdict(r['diff'], r['scatter'])} |")
    bo, bd = ours.get("bekker") or {}, deme.get("bekker") or {}
    if bo and bd:
        out += ["", "| Bekker fit (z ≥ 2 mm, both widths) | n | k_c (N/m^(n+1)) | k_phi (N/m^(n+2)) | R² |",
                "|---|---:|---:|---:|---:|",
                *(f"| {name} | {b['n']:.3f} | {b['k_c']:.4g} | {b['k_phi']:.4g} | {b['r2']:.3f} |"
                  for name, b in (("ours", bo), ("DEME", bd)))]
    if wheel:
        out += ["", "| slip | DP ours / DEME (N) | torque ours / DEME (N m) | sinkage ours / DEME (mm) | RTF ours / DEME |",
                "|---:|---|---|---|---|"]
        d_at = {round(w["slip"], 6): w for w in deme["wheels"]}
        for w in ours["wheels"]:
            d = d_at.get(round(w["slip"], 6))
            if d is None:
                continue
            rtf = [x["sim_time"] / x["wall_time"] for x in (w, d)]
            out.append(f"| {w['slip']:g} | {w['drawbar_pull']:.3g} / {d['drawbar_pull']:.3g} | "
                       f"{w['torque']:.3g} / {d['torque']:.3g} | {1e3 * w['sinkage']:.2f} / {1e3 * d['sinkage']:.2f} | "
                       f"{rtf[0]:.3g} / {rtf[1]:.3g} |")
    return "\n".join(out) + "\n"


def draw(path: Path, ours: dict, deme: dict, scatter: dict | None) -> bool:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    runs = [("ours", ours, "-"), ("DEME", deme, "--")] + ([("ours, " + scatter["card"], scatter, ":")] if scatter else [])
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    for label, data, style in runs:
        for k, p in enumerate(data["plates"]):
            ax[0].plot(1e3 * np.asarray(p["sinkage"]), np.asarray(p["pressure"]) / 1e3, style, color=f"C{k}", lw=1,
                       label=f"{label}, {p['name']}")
        w = sorted(data["wheels"], key=lambda r: r["slip"])
        s = [r["slip"] for r in w]
        ax[1].plot(s, [r["drawbar_pull"] for r in w], "o" + style, label=label)
        ax[2].plot(s, [100 * r["torque"] for r in w], "s" + style, label=label)
    ax[0].set(xlabel="sinkage (mm)", ylabel="pressure (kPa)", title="plate sinkage", xlim=(0, None))
    ax[1].set(xlabel="slip", ylabel="drawbar pull (N)", title="wheel: drawbar pull")
    ax[2].set(xlabel="slip", ylabel="torque (N cm)", title="wheel: driving torque")
    for a in ax:
        a.legend(fontsize=7)
    fig.suptitle(f"ours vs DEME, {ours['card']}, {ours['grains']:,} grains")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.peers.terra_compare", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ours", type=Path)
    ap.add_argument("deme", type=Path)
    ap.add_argument("--scatter", type=Path, default=None, help="ours on the same bed on another device")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "results")
    args = ap.parse_args(argv)
    try:
        ours, deme = load(args.ours), load(args.deme)
        check_same_scene(ours, deme, (args.ours.name, args.deme.name))
        scatter = None
        if args.scatter:
            scatter = load(args.scatter)
            check_same_scene(ours, scatter, (args.ours.name, args.scatter.name), same_card=False)
        if not args.out.is_dir():
            raise Mismatch(f"--out {args.out}: not a directory")
    except Mismatch as exc:
        print(f"terra_compare: {exc}", file=sys.stderr)
        return 2
    stem = args.out / f"terramechanics_vs_deme_{device_tag('cpu' if ours['card'] == 'cpu' else 'cuda', ours['card'])}"
    text = report(ours, deme, scatter, (args.ours.name, args.deme.name, args.scatter.name if args.scatter else None))
    stem.with_suffix(".md").write_text(text)
    drew = draw(stem.with_suffix(".png"), ours, deme, scatter)
    print(text + f"wrote {stem}.md" + (" and .png" if drew else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
