"""How much the wheel's figures hang on the rolling-resistance law: ours on the wheel scene with
three rolling laws, beside DEME's run of the same scene.

    python -m impetus_ros.bench.peers.wheel_rolling [--deme results/terramechanics_deme_<card>.json]
                                                     [--slips 0.1 0.5] [--device cpu] [--out DIR]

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
  none         no rolling resistance (mu_r 0), the limit of a law that holds nothing still.
If the engines' gap is a matter of the rolling law, DEME's figures lie between the variants that
hold less and more; the table gives each variant's figures and DEME's, slip by slip.
"""
from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

from .. import terramechanics as tm

VARIANTS = ("as_shipped", "deme_lever", "none")


def variant_scene(name: str) -> dict:
    """The wheel scene's mapping for one variant, from the bed's grains (no saved history)."""
    raw = copy.deepcopy(tm.read_scene(tm.WHEEL_SCENE))
    raw["world"].pop("initial_state", None)
    raw["particles"] = []
    mu_r = float(raw["material"]["rolling_friction"])
    if name == "deme_lever":  # a tool material, so that the pair rule can name it
        raw["materials"] = {"tool": dict(raw["material"])}
        raw["material"]["rolling_friction"] = 2.0 * mu_r
        raw["material_pairs"] = [{"materials": ["default", "tool"], "rolling_friction": mu_r}]
        for c in raw["colliders"]:
            c["material"] = "tool"
    elif name == "none":
        raw["material"]["rolling_friction"] = 0.0
    elif name != "as_shipped":
        raise ValueError(f"variant: one of {', '.join(VARIANTS)}, got {name!r}")
    return raw


def make_world(name: str, device: str):
    from impetus_ros.physics import World
    x, r = tm.bed_grains(tm.BED_FILE)
    return World.from_scene(tm._loaded(variant_scene(name), tm.CONFIG).with_particles(x, r), device=device)


def run(name: str, slips, device: str, log=print) -> list[dict]:
    world = make_world(name, device)
    world.step(1)
    rows = []
    for s in slips:
        world.reset()
        r = tm.drive_wheel(world, s)
        rows.append({"variant": name, "slip": s, "drawbar_pull": r.drawbar_pull, "torque": r.torque,
                     "sinkage": r.sinkage, "sinkage_static": r.sinkage_static, "rtf": r.rtf})
        log(f"  {name} slip {s:g}: DP {r.drawbar_pull:.3g} N, torque {r.torque:.3g} N m, sinkage "
            f"{1e3 * r.sinkage:.2f} mm (static {1e3 * r.sinkage_static:.2f}), RTF {r.rtf:.3g}", flush=True)
    return rows


def report(rows: list[dict], deme: dict | None, card: str, command: str) -> str:
    d_at = {w["slip"]: w for w in (deme or {}).get("wheels", [])}
    names = [v for v in VARIANTS if any(r["variant"] == v for r in rows)]
    by = {(r["variant"], r["slip"]): r for r in rows}
    slips = sorted({r["slip"] for r in rows})
    head = ["slip", *(f"{v}" for v in names)] + ([f"DEME ({deme['card']})"] if deme else [])
    out = [f"# The wheel against the rolling-resistance law, {card}", "",
           f"`{command}` (`bench/peers/wheel_rolling.py`: its docstring has the variants). Ours from the shipped "
           f"bed's grains at rest, no history; each cell drawbar pull (N) / driving torque (N m) / sinkage (mm), "
           f"static sinkage below.", "",
           "| " + " | ".join(head) + " |", "|---:|" + "---|" * (len(head) - 1)]
    for s in slips:
        cells = [f"{by[(v, s)]['drawbar_pull']:.3g} / {by[(v, s)]['torque']:.3g} / {1e3 * by[(v, s)]['sinkage']:.2f}"
                 if (v, s) in by else "—" for v in names]
        if deme:
            w = d_at.get(s)
            cells.append(f"{w['drawbar_pull']:.3g} / {w['torque']:.3g} / {1e3 * w['sinkage']:.2f}" if w else "—")
        out.append(f"| {s:g} | " + " | ".join(cells) + " |")
    statics = [f"{v} {1e3 * by[(v, slips[0])]['sinkage_static']:.2f} mm" for v in names if (v, slips[0]) in by]
    if deme and slips[0] in d_at:
        statics.append(f"DEME {1e3 * d_at[slips[0]]['sinkage_static']:.2f} mm")
    out += ["", "Static sinkage (before the drive, slip " + f"{slips[0]:g}): " + ", ".join(statics) + "."]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.peers.wheel_rolling", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--slips", type=float, nargs="+", default=list(tm.SLIPS))
    ap.add_argument("--deme", type=Path, default=None, help="a DEME terramechanics JSON to set beside ours")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", type=Path, default=tm.RESULTS)
    args = ap.parse_args(argv)
    for s in args.slips:
        if not 0.0 <= s < 1.0:
            ap.error(f"--slips: each must be in [0, 1), got {s:g}")
    if not args.out.is_dir():
        ap.error(f"--out {args.out}: not a directory")
    deme = None
    if args.deme:
        try:
            deme = json.loads(args.deme.read_text())
            if not isinstance(deme, dict) or "DEME" not in str(deme.get("code", "")) or "wheels" not in deme:
                raise ValueError("not a DEME terramechanics results file")
        except (OSError, ValueError) as exc:
            ap.error(f"--deme {args.deme}: {exc}")
    from ..results_files import bench_device, device_tag
    device = bench_device(args.device)
    import warp as wp
    card = "cpu" if device == "cpu" else wp.get_device(device).name
    rows = []
    for v in args.variants:
        rows += run(v, args.slips, device)
    command = ("python -m impetus_ros.bench.peers.wheel_rolling"
               + (f" --deme {args.deme.name}" if args.deme else "")
               + (f" --device {args.device}" if device != "cpu" else "")
               + (f" --slips {' '.join(f'{s:g}' for s in args.slips)}" if list(args.slips) != list(tm.SLIPS) else ""))
    text = report(rows, deme, "CPU" if card == "cpu" else card, command)
    path = args.out / f"wheel_rolling_{device_tag(device, card)}.md"
    path.write_text(text)
    print(text + f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
