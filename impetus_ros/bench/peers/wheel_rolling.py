"""How much the wheel's figures hang on the rolling-resistance law: ours on the wheel scene with
five rolling-resistance settings, beside DEME's runs of the same scene.

    python -m impetus_ros.bench.peers.wheel_rolling [--deme results/terramechanics_deme_<card>.json]
                                                     [--slips 0.1 0.5] [--dt S] [--device cpu] [--out DIR]

Ours and DEME differ in the wheel's drawbar pull and sinkage beyond what ours differs from itself
(terra_compare). The peer's docstring (deme_terramechanics.py) names the rolling laws as a known
difference: ours is EPSD, a rotational spring capped at mu_r R* F_n, which holds a contact still;
DEME's is a constant torque Crr |F_n| with the lever R (ours R* = R / 2 between two like grains),
against the contact points' velocity from spin, so nothing holds a contact that is not rolling.
Between two grains that velocity is R (w_A + w_B) x n: DEME's term damps their common spin and
leaves their relative rolling free (the peer's docstring has the lines): between grains it is
nearer to "none" below than to EPSD.
The variants, each from the shipped bed's grains at rest with no history (as DEME starts
from them):
  as_shipped   EPSD, mu_r 0.05 on every contact (config/wheel_on_sand.yaml);
  deme_lever   EPSD with DEME's cap: mu_r 0.10 grain on grain, 0.05 on the walls and the wheel.
               They then need a material of their own, the grains' (E* = E / 2(1 - nu^2) on
               them, half a rigid tool's; a stiffer one would raise every contact's substeps);
  tools_only   EPSD on the walls and the wheel (mu_r 0.05), none between grains (mu_r 0): where
               DEME's term and EPSD agree (a wall: rolling_pair's `wall`) it is kept, where DEME's
               leaves relative rolling free (rolling_pair's `gear`) it is dropped. (DEME's term
               also damps two grains' common spin, which no EPSD setting does.)
  walls_only   tools_only without it on the wheel too (its inline material: rolling_friction 0):
               a grain rolling on the spinning rim without slip is the gear case again, which
               DEME's term leaves free and EPSD resists; only the still walls keep mu_r 0.05.
  none         no rolling resistance (mu_r 0), the limit of a law that holds nothing still.
If the engines' gap is a matter of the rolling law, DEME's figures lie between the variants that
hold less and more; the table gives each variant's figures and DEME's, slip by slip.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import sys
from pathlib import Path

from .. import terramechanics as tm
from .terra_compare import GOAL, measure_difference

VARIANTS = ("as_shipped", "deme_lever", "tools_only", "walls_only", "none")


def variant_scene(name: str, dt: float | None = None) -> dict:
    """The wheel scene's mapping for one variant, from the bed's grains (no saved history);
    ``dt``: instead of the scene's."""
    raw = copy.deepcopy(tm.read_scene(tm.WHEEL_SCENE))
    raw["world"].pop("initial_state", None)
    if dt is not None:
        raw["world"]["dt"] = float(dt)
    raw["particles"] = []
    mu_r = float(raw["material"]["rolling_friction"])
    if name == "deme_lever":  # a tool material, so that the pair rule can name it
        raw["materials"] = {"tool": dict(raw["material"])}
        raw["material"]["rolling_friction"] = 2.0 * mu_r
        raw["material_pairs"] = [{"materials": ["default", "tool"], "rolling_friction": mu_r}]
        for c in raw["colliders"]:
            c["material"] = "tool"
    elif name in ("tools_only", "walls_only"):  # the walls (and the wheel) stay rigid, with the grains' mu_r
        raw["material_pairs"] = [{"materials": ["default", "default"], "rolling_friction": 0.0}]
        if name == "walls_only":
            wheel = next(c for c in raw["colliders"] if c["name"] == tm.WHEEL)
            own = wheel.get("material")
            if own is not None and not isinstance(own, dict):
                raise ValueError(f"walls_only: the wheel's material must be inline, got {own!r}")
            wheel["material"] = {**(own or {}), "rolling_friction": 0.0}
    elif name == "none":
        raw["material"]["rolling_friction"] = 0.0
    elif name != "as_shipped":
        raise ValueError(f"variant: one of {', '.join(VARIANTS)}, got {name!r}")
    return raw


def make_world(name: str, device: str, dt: float | None = None):
    from impetus_ros.physics import World
    x, r = tm.bed_grains(tm.BED_FILE)
    return World.from_scene(tm._loaded(variant_scene(name, dt), tm.CONFIG).with_particles(x, r), device=device)


def run(name: str, slips, device: str, dt: float | None = None, log=print) -> list[dict]:
    """Ours' rows of one variant; ``dt``: instead of the scene's, with the wheel's control
    period kept in time (tm.control_steps_for)."""
    world = make_world(name, device, dt)
    world.step(1)
    rows = []
    for s in slips:
        world.reset()
        r = tm.drive_wheel(world, s, control_steps=tm.control_steps_for(world.dt))
        rows.append({"variant": name, "slip": s, "dt": world.dt, "drawbar_pull": r.drawbar_pull, "torque": r.torque,
                     "sinkage": r.sinkage, "sinkage_static": r.sinkage_static, "rtf": r.rtf})
        log(f"  {name} slip {s:g}: DP {r.drawbar_pull:.3g} N, torque {r.torque:.3g} N m, sinkage "
            f"{1e3 * r.sinkage:.2f} mm (static {1e3 * r.sinkage_static:.2f}), RTF {r.rtf:.3g}", flush=True)
    return rows


def deme_label(d: dict) -> str:
    crr, every = d.get("grain_rolling"), d.get("rolling")
    parts = ([f"Crr {every:g}"] if every is not None else []) + (
        [f"Crr {crr:g} between grains"] if crr is not None else [])
    return f"DEME, {', '.join(parts)} ({d['card']})" if parts else f"DEME ({d['card']})"


def scene_dt() -> float:
    return float(tm.read_scene(tm.WHEEL_SCENE)["world"]["dt"])


def is_scene_dt(dt: float) -> bool:
    return math.isclose(dt, scene_dt(), rel_tol=1e-9)


def rows_dt(rows: list[dict]) -> float:
    """The dt ours' rows ran at (rows from before the --dt option ran at the scene's); ValueError
    for rows of more than one."""
    own = scene_dt()
    try:
        dts = {float(r.get("dt", own)) for r in rows}
    except (TypeError, ValueError):
        raise ValueError("a row whose dt is not a number") from None
    if len(dts) != 1:
        raise ValueError(f"rows from more than one dt ({', '.join(f'{d:g}' for d in sorted(dts))} s)")
    return dts.pop()


def report(rows: list[dict], demes: list[dict], card: str, command: str, commit: str | None = None) -> str:
    dt = rows_dt(rows)
    d_at = [{w["slip"]: w for w in d.get("wheels", [])} for d in demes]
    names = [v for v in VARIANTS if any(r["variant"] == v for r in rows)]
    by = {(r["variant"], r["slip"]): r for r in rows}
    slips = sorted({r["slip"] for r in rows})
    head = ["slip", *(f"{v}" for v in names)] + [deme_label(d) for d in demes]
    out = [f"# The wheel against the rolling-resistance law, {card}", "",
           f"Ours at impetus_ros {commit} on {card}, dt {dt:g} s (the scene's: {scene_dt():g} s); each DEME "
           f"column from its own run, on the card it names.", "",
           f"`{command}` (`bench/peers/wheel_rolling.py`: its docstring has the variants). Ours from the shipped "
           f"bed's grains at rest, no history; each cell drawbar pull (N) / driving torque (N m) / sinkage (mm), "
           f"static sinkage below.", "",
           "| " + " | ".join(head) + " |", "|---:|" + "---|" * (len(head) - 1)]
    for s in slips:
        cells = [f"{by[(v, s)]['drawbar_pull']:.3g} / {by[(v, s)]['torque']:.3g} / {1e3 * by[(v, s)]['sinkage']:.2f}"
                 if (v, s) in by else "—" for v in names]
        for at in d_at:
            w = at.get(s)
            cells.append(f"{w['drawbar_pull']:.3g} / {w['torque']:.3g} / {1e3 * w['sinkage']:.2f}" if w else "—")
        out.append(f"| {s:g} | " + " | ".join(cells) + " |")
    statics = [f"{v} {1e3 * by[(v, slips[0])]['sinkage_static']:.2f} mm" for v in names if (v, slips[0]) in by]
    statics += [f"{deme_label(d)} {1e3 * at[slips[0]]['sinkage_static']:.2f} mm"
                for d, at in zip(demes, d_at) if slips[0] in at]
    out += ["", "Static sinkage (before the drive, slip " + f"{slips[0]:g}): " + ", ".join(statics) + "."]
    if demes:
        out += agreement(names, by, demes, d_at)
    return "\n".join(out) + "\n"


def agreement(names: list[str], by: dict, demes: list[dict], d_at: list[dict]) -> list[str]:
    """Each variant against each DEME column, as terra_compare measures a wheel: the mean over
    the slips both ran of |ours - DEME| over DEME's mean |figure|, per figure."""
    head = ["variant"] + [deme_label(d) for d in demes]
    out = ["", f"Difference from each DEME column over the slips both ran (terra_compare's measure: mean "
           f"|ours - DEME| / mean |DEME|; drawbar pull / torque / sinkage; goal <= {GOAL:.0%}):", "",
           "| " + " | ".join(head) + " |", "|---|" + "---|" * (len(head) - 1)]
    for v in names:
        cells = []
        for at in d_at:
            shared = [s for s in sorted(at) if (v, s) in by]
            if not shared:
                cells.append("—")
                continue
            diffs = [measure_difference([by[(v, s)][k] for s in shared], [at[s][k] for s in shared])[0]
                     for k in ("drawbar_pull", "torque", "sinkage")]
            cells.append(" / ".join(f"{d:.0%}" for d in diffs) + ("" if len(shared) > 1 else " (1 slip)"))
        out.append(f"| {v} | " + " | ".join(cells) + " |")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.peers.wheel_rolling", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--slips", type=float, nargs="+", default=list(tm.SLIPS))
    ap.add_argument("--deme", type=Path, nargs="+", default=[],
                    help="DEME terramechanics JSONs to set beside ours "
                         "(deme_terramechanics [--grain-rolling] [--rolling])")
    ap.add_argument("--rows", type=Path, nargs="+", default=[],
                    help="write ours' rows to this JSON; with --from-rows, read these (one device) instead")
    ap.add_argument("--from-rows", action="store_true", help="only rewrite the table from --rows")
    ap.add_argument("--dt", type=float, default=None, help="ours' step instead of the scene's")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", type=Path, default=tm.RESULTS)
    args = ap.parse_args(argv)
    for s in args.slips:
        if not 0.0 <= s < 1.0:
            ap.error(f"--slips: each must be in [0, 1), got {s:g}")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        ap.error(f"--dt must be a finite step > 0 s, got {args.dt:g}")
    if args.dt is not None and args.from_rows:
        ap.error("--dt runs ours; with --from-rows the rows give it")
    if not args.out.is_dir():
        ap.error(f"--out {args.out}: not a directory")
    demes = []
    for path in args.deme:
        try:
            d = json.loads(path.read_text())
            if not isinstance(d, dict) or "DEME" not in str(d.get("code", "")) or "wheels" not in d:
                raise ValueError("not a DEME terramechanics results file")
        except (OSError, ValueError) as exc:
            ap.error(f"--deme {path}: {exc}")
        demes.append(d)
    if args.from_rows and not args.rows:
        ap.error("--from-rows needs --rows")
    if not args.from_rows and len(args.rows) > 1:
        ap.error("--rows: one file to write")
    from ..results_files import bench_device, device_tag
    device = bench_device(args.device)
    import warp as wp
    card = "cpu" if device == "cpu" else wp.get_device(device).name
    from ..source_commit import source_commit
    commit = source_commit()
    if args.from_rows:
        saved = [json.loads(p.read_text()) for p in args.rows]
        if len({(d["card"], d["commit"]) for d in saved}) != 1:
            ap.error("--rows: files from more than one device or commit")
        rows = [r for d in saved for r in d["rows"]]
        card, device, commit = saved[0]["card"], saved[0]["device"], saved[0]["commit"]
    else:
        rows = []
        for v in args.variants:
            rows += run(v, args.slips, device, args.dt)
        if args.rows:
            args.rows[0].write_text(json.dumps({"card": card, "device": device, "commit": commit, "rows": rows},
                                               indent=1))
    slips_run = sorted({r["slip"] for r in rows})
    try:
        dt = rows_dt(rows)  # (ours' own run has one)
    except ValueError as exc:
        ap.error(f"--rows: {exc}")
    command = ("python -m impetus_ros.bench.peers.wheel_rolling"
               + (" --deme " + " ".join(p.name for p in args.deme) if args.deme else "")
               + (f" --device {args.device}" if device != "cpu" else "")
               + (f" --dt {dt!r}" if not is_scene_dt(dt) else "")
               + (f" --slips {' '.join(f'{s:g}' for s in slips_run)}" if slips_run != sorted(tm.SLIPS) else ""))
    text = report(rows, demes, "CPU" if card == "cpu" else card, command, commit)
    path = args.out / f"wheel_rolling_{device_tag(device, card)}{'' if is_scene_dt(dt) else f'_dt{dt!r}'}.md"
    path.write_text(text)
    print(text + f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
