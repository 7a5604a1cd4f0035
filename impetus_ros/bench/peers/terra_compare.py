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
each engine-to-engine difference: the mean |other - ours|, on DEME's scale as the difference is, so
the two columns read alike. A difference inside it is not one the scene can resolve. The goal
column reads the issue's 10%.

The files are checked whole before anything is written (one line and exit 2 otherwise): both
runs of one bed and one card with the same plates and slips, a DEME file as the second argument
and only there, sinkage rising along each curve, every figure finite; the scatter run on another
card. The .md and .png are written whole or not at all.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from ..terramechanics import FIT_FROM
from .deme_terramechanics import card_tag

GOAL = 0.10  # mean difference over a curve
GRID_POINTS = 200
WHEEL_MEASURES = (("drawbar_pull", "drawbar pull", "N", 1.0), ("torque", "driving torque", "N m", 1.0),
                  ("sinkage", "sinkage", "mm", 1e3))


class Mismatch(ValueError):
    """The two files are not the same scene on the same card."""


def load(path: Path, role: str) -> dict:
    """The results file at ``path``, checked whole (Mismatch naming the file and the field): a
    mapping with the card, the bed (grains, dt, scale), plates whose sinkage rises and whose
    pressures are finite, wheels whose figures are finite. ``role`` "ours" or "DEME": a DEME file
    names DEME in its `code`, ours does not."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise Mismatch(f"{path}: not a readable results JSON ({exc})") from None

    def fail(where: str, why: str):
        raise Mismatch(f"{path}: {where}: {why}")

    if not isinstance(data, dict):
        fail("the file", "not a JSON object (not a terramechanics results file)")
    for key in ("card", "grains", "dt", "plates", "wheels"):
        if key not in data:
            fail(key, "missing (not a terramechanics results file)")
    if not isinstance(data["card"], str) or not data["card"]:
        fail("card", f"must be the card's name, got {data['card']!r}")
    for key in ("grains", "dt", "scale"):
        if key in data and not _finite(data[key]):
            fail(key, f"must be a number, got {data[key]!r}")
    is_deme = "DEME" in str(data.get("code", ""))
    if (role == "DEME") != is_deme:
        fail("code", "a DEME run's file is the second argument" if is_deme else "not a DEME run's file")
    for key in ("plates", "wheels"):
        if not isinstance(data[key], list) or not all(isinstance(r, dict) for r in data[key]):
            fail(key, "must be a list of objects")
    for k, p in enumerate(data["plates"]):
        where = f"plates[{k}]"
        if not isinstance(p.get("name"), str) or not _finite(p.get("b")):
            fail(where, "needs a name and a width b")
        z, pr = p.get("sinkage"), p.get("pressure")
        if not (isinstance(z, list) and isinstance(pr, list) and len(z) == len(pr) >= 2):
            fail(where, "sinkage and pressure must be lists of one length (two points or more)")
        if not all(_finite(v) for v in z + pr):
            fail(where, "sinkage and pressure must be finite numbers")
        if not all(b > a for a, b in zip(z, z[1:])):
            fail(f"{where}.sinkage", "must rise from sample to sample (one pass down)")
    for k, w in enumerate(data["wheels"]):
        for key in ("slip", "drawbar_pull", "torque", "sinkage", "sim_time", "wall_time"):
            if not _finite(w.get(key)):
                fail(f"wheels[{k}].{key}", f"must be a finite number, got {w.get(key)!r}")
        if w["wall_time"] <= 0:
            fail(f"wheels[{k}].wall_time", f"must be more than 0, got {w['wall_time']!r}")
    return data


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_same_scene(a: dict, b: dict, names: tuple[str, str], same_card: bool = True):
    if same_card and a["card"] != b["card"]:
        raise Mismatch(f"{names[0]} ran on {a['card']}, {names[1]} on {b['card']}: compare runs of one card")
    if not same_card and a["card"] == b["card"]:
        raise Mismatch(f"{names[1]} ran on {b['card']} as {names[0]} did: the scatter is ours on another device")
    for key in ("grains", "dt", "scale"):
        if a.get(key) != b.get(key):
            raise Mismatch(f"{names[0]} has {key} {a.get(key)}, {names[1]} {b.get(key)}: not the same bed")
    for key, field in (("plates", "name"), ("wheels", "slip")):
        mine = sorted(r[field] for r in a[key])
        theirs = sorted(r[field] for r in b[key])
        if mine != theirs:
            raise Mismatch(f"{names[0]} has {key} {mine}, {names[1]} {theirs}: not the same runs")
    if not a["plates"] and not a["wheels"]:
        raise Mismatch(f"{names[0]}: no plates and no wheels to compare")


def curve_difference(z_a, p_a, z_b, p_b, z_s=None, p_s=None):
    """(mean |a - b| / mean b, mean (a - b) / mean b, (z from, z to), mean |s - a| / mean b or
    None) of p(z) curves a and b (and s, the scatter run) on one grid over the sinkage all of them
    reached past FIT_FROM; None when they share none, or b is zero there. Every figure is on b's
    scale, so the difference and the scatter read alike."""
    curves = [(np.asarray(z, float), np.asarray(p, float)) for z, p in ((z_a, p_a), (z_b, p_b), (z_s, p_s))
              if z is not None]
    low = max([FIT_FROM] + [z.min() for z, _ in curves])
    top = min(z.max() for z, _ in curves)
    if top <= low:
        return None
    grid = np.linspace(low, top, GRID_POINTS)
    a, b, *s = (np.interp(grid, *_increasing(z, p)) for z, p in curves)
    scale = np.abs(b).sum()
    if scale == 0:
        return None
    scatter = float(np.abs(s[0] - a).sum() / scale) if s else None
    return float(np.abs(a - b).sum() / scale), float((a - b).sum() / scale), (float(low), float(top)), scatter


def _increasing(z, p):
    order = np.argsort(z, kind="stable")
    return z[order], p[order]


def plate_rows(ours: dict, deme: dict, scatter: dict | None) -> list[dict]:
    """A row per plate (Mismatch for one the two runs cannot be compared on)."""
    rows = []
    by_name = {p["name"]: p for p in deme["plates"]}
    other = {p["name"]: p for p in scatter["plates"]} if scatter else {}
    for p in ours["plates"]:
        d, o = by_name[p["name"]], other.get(p["name"], {})
        diff = curve_difference(p["sinkage"], p["pressure"], d["sinkage"], d["pressure"],
                                o.get("sinkage"), o.get("pressure"))
        if diff is None:
            raise Mismatch(f"plate {p['name']}: the runs share no sinkage past {1e3 * FIT_FROM:g} mm with "
                           f"a pressure from DEME: nothing to compare")
        rows.append({"name": p["name"], "b": p["b"], "diff": diff[0], "bias": diff[1], "span": diff[2],
                     "scatter": diff[3]})
    return rows


def measure_difference(a: list[float], b: list[float]) -> tuple[float, float]:
    """(mean |a - b| / mean |b|, mean (a - b) / mean |b|) over paired points."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.abs(b).mean()
    if scale == 0:
        raise Mismatch("a DEME wheel figure is 0 at every slip: no scale to compare on")
    return float(np.abs(a - b).mean() / scale), float((a - b).mean() / scale)


def wheel_rows(ours: dict, deme: dict, scatter: dict | None) -> tuple[list[float], list[dict]]:
    """The slips, and per measure its difference, bias and scatter (the scatter run against ours
    over the slips it shares), all on DEME's scale."""
    d_at = {w["slip"]: w for w in deme["wheels"]}
    s_at = {w["slip"]: w for w in scatter["wheels"]} if scatter else {}
    slips = sorted(w["slip"] for w in ours["wheels"])
    o_at = {w["slip"]: w for w in ours["wheels"]}
    rows = []
    if not slips:
        return slips, rows
    for key, label, unit, _ in WHEEL_MEASURES:
        ours_v = [o_at[s][key] for s in slips]
        deme_v = [d_at[s][key] for s in slips]
        diff, bias = measure_difference(ours_v, deme_v)
        shared = [s for s in slips if s in s_at]
        spread = None
        if shared:
            gap = np.abs([s_at[s][key] - o_at[s][key] for s in shared]).mean()
            spread = float(gap / np.abs([d_at[s][key] for s in shared]).mean())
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
                    f"{ours['card']}, on DEME's scale as the difference is." if scatter else "No scatter run given.")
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
        out += ["", "| slip | DP ours / DEME (N) | torque ours / DEME (N m) | sinkage ours / DEME (mm) "
                "| RTF ours / DEME |",
                "|---:|---|---|---|---|"]
        d_at = {w["slip"]: w for w in deme["wheels"]}
        for w in ours["wheels"]:
            d = d_at[w["slip"]]  # the same slips: check_same_scene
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
    runs = [("ours", ours, "-"), ("DEME", deme, "--")]
    if scatter:
        runs.append(("ours, " + scatter["card"], scatter, ":"))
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
    fig.savefig(path, dpi=110, format="png")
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
        ours, deme = load(args.ours, "ours"), load(args.deme, "DEME")
        check_same_scene(ours, deme, (args.ours.name, args.deme.name))
        scatter = None
        if args.scatter:
            scatter = load(args.scatter, "ours")
            check_same_scene(ours, scatter, (args.ours.name, args.scatter.name), same_card=False)
        if not args.out.is_dir():
            raise Mismatch(f"--out {args.out}: not a directory")
        if not os.access(args.out, os.W_OK | os.X_OK):
            raise Mismatch(f"--out {args.out}: cannot be written")
        text = report(ours, deme, scatter, (args.ours.name, args.deme.name,
                                            args.scatter.name if args.scatter else None))
    except Mismatch as exc:
        print(f"terra_compare: {exc}", file=sys.stderr)
        return 2
    stem = args.out / f"terramechanics_vs_deme_{card_tag(ours['card'])}"
    md, png = stem.with_name(stem.name + ".md"), stem.with_name(stem.name + ".png")
    try:  # both files whole or neither: each written beside itself, then renamed
        drew = draw(png.with_name(png.name + ".partial"), ours, deme, scatter)
        md.with_name(md.name + ".partial").write_text(text)
        if drew:  # the plot first: a folder in its way stops it before the table is in place
            png.with_name(png.name + ".partial").replace(png)
        md.with_name(md.name + ".partial").replace(md)
    except OSError as exc:
        for f in (md, png):
            f.with_name(f.name + ".partial").unlink(missing_ok=True)
        print(f"terra_compare: cannot write {stem}.md / .png: {exc}", file=sys.stderr)
        return 2
    print(text + f"wrote {md}" + (" and .png" if drew else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
