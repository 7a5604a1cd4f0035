"""The wheel on sand at 100k grains and more: its real-time factor against the time step, and what
each step does to the drawbar pull, torque and sinkage (error against run time).

    python -m impetus_ros.bench.wheel_realtime [--length 32] [--dts 2.5e-5 5e-5 1e-4]
        [--slips 0.2 0.5] [--travel 0.5] [--device cuda] [--beds DIR] [--out DIR]

The bed is terramechanics' sand bed made --length times as long along x: the same grains (3.6 and
4.4 mm) and the same 12 cm cross-section, so 32 gives 101,152 grains. It is settled once
(terramechanics.bed_for, kept under --beds). Each dt runs the wheel of config/wheel_on_sand.yaml
(terramechanics.drive_wheel: its load, speed, height control and slip) at each slip for --travel m,
one substep a step, with the control period kept at the scene's 0.5 ms. The scene's own dt is
5e-5 s. World.stable_dt gives 1.5e-4 s for this sand at its 1 m/s impact cap; the automatic rule
keeps half of that, so a dt of 1e-4 s would run as two substeps unless one is asked for, as here.

Per run: the RTF is simulated over wall seconds for the whole run (sinking in and driving, the
control loop's reads included: a controller in the loop pays them too). Each dt runs two control
loops (--loops): `waits` reads each period's wrench before it launches the next; `ahead` launches
the next period first (World.step with wait=False), so the host's work overlaps the device's and
the height acts on the wrench of the period before, 0.5 ms older, as on a ROS graph. DP, T and sinkage are means
over the second half of the travel, each with its standard error from BLOCKS block means
(neighbouring control periods are correlated; blocks a few cm long are not). Each mean is also set
against the smallest dt's: the difference, and whether it exceeds two combined standard errors.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from . import terramechanics as tm
from .results_files import bench_device, write_results

RESULTS = Path(__file__).parent / "results"
DTS = (2.5e-5, 5e-5, 1e-4)
SLIPS = (0.2, 0.5)
LOOPS = ("waits", "ahead")
LENGTH = 32
TRAVEL = 0.5  # m driven; its second half (25 cm, ~30 grain diameters) is averaged
BLOCKS = 10
MEASURES = (("drawbar_pull", "DP (N)", 1.0, ".3f"), ("torque", "T (N m)", 1.0, ".4f"),
            ("sinkage", "sinkage (mm)", 1e3, ".2f"))


def block_error(values, blocks: int = BLOCKS) -> float:
    """The standard error of the mean of a correlated series, from the spread of its block means."""
    v = np.asarray(values, dtype=float)
    k = min(blocks, len(v))
    if k < 2:
        return float("nan")
    means = np.array([b.mean() for b in np.array_split(v, k)])
    return float(means.std(ddof=1) / math.sqrt(k))


def second_half(run: tm.WheelRun, x0: float, travel: float) -> dict:
    """Each measure's samples over the second half of the travel, as drive_wheel averages them."""
    t = np.array(run.trace, dtype=float)  # x, DP, T, sinkage per control period
    t = t[t[:, 0] >= x0 + travel / 2]
    return {"drawbar_pull": t[:, 1], "torque": t[:, 2], "sinkage": t[:, 3]}


def wheel_world(bed: Path, length: int, dt: float, device: str):
    """The wheel scene on ``bed`` at ``dt``, one substep a step."""
    return tm.make_world(tm.WHEEL_SCENE, 1.0, bed, device, length=length, dt=dt, substeps=1)


def run_dt(world, slips, travel: float, sink_time: float, loop: str = "waits") -> list[dict]:
    """The wheel driven at each slip in ``world`` (wheel_world), from its initial bed each time,
    in control loop ``loop`` (LOOPS)."""
    control_steps = tm.control_steps_for(world.dt)
    world.step(1)  # compile or load the kernels before anything is timed
    rows = []
    for s in slips:
        world.reset()
        x0 = float(world.collider_pose(tm.WHEEL)[0][0])
        run = tm.drive_wheel(world, s, travel=travel, sink_time=sink_time, control_steps=control_steps,
                             ahead=loop == "ahead")
        samples = second_half(run, x0, travel)
        row = {"dt": world.dt, "loop": loop, "substeps": world.substeps, "grains": world.count, "slip": s,
               "rtf": run.rtf, "sim_time": run.sim_time, "wall_time": run.wall_time,
               "steps_per_s": run.sim_time / world.dt / run.wall_time,
               "sinkage_static": run.sinkage_static, "vertical_force": run.vertical_force}
        for key, *_ in MEASURES:
            row[key] = float(np.mean(samples[key]))
            row[key + "_se"] = block_error(samples[key])
        rows.append(row)
        print(f"dt {world.dt:g}, loop {loop}: slip {s:g}: RTF {run.rtf:.3g} ({row['steps_per_s']:.3g} steps/s), "
              + ", ".join(f"{key} {row[key] * f:{spec}} ± {row[key + '_se'] * f:{spec}}"
                          for key, _, f, spec in MEASURES), flush=True)
    return rows


def against_reference(rows: list[dict]) -> list[dict]:
    """Each row's difference from the smallest dt's row at its slip (its waiting loop where it
    ran), in units of their combined standard error (z) and as a fraction of the reference."""
    ref_dt = min(r["dt"] for r in rows)
    refs = {}
    for r in rows:
        if r["dt"] == ref_dt and (r["slip"] not in refs or r.get("loop") == "waits"):
            refs[r["slip"]] = r
    out = []
    for r in rows:
        ref = refs.get(r["slip"])
        d = {"dt": r["dt"], "loop": r.get("loop", "waits"), "slip": r["slip"], "reference": r is ref}
        for key, *_ in MEASURES:
            diff = r[key] - ref[key] if ref else float("nan")
            se = math.hypot(r[key + "_se"], ref[key + "_se"]) if ref else float("nan")
            d[key] = diff
            d[key + "_rel"] = diff / abs(ref[key]) if ref and ref[key] != 0 else float("nan")
            if math.isnan(se) or math.isnan(diff):
                d[key + "_z"] = float("nan")  # too few blocks to tell, or no reference
            else:
                d[key + "_z"] = diff / se if se > 0 else (0.0 if diff == 0 else math.copysign(math.inf, diff))
        out.append(d)
    return out


def report(card: str, command: str, rows: list[dict], diffs: list[dict], length: int, travel: float) -> list[str]:
    from .validation.sweep import header
    lines = [header(card, command), "",
             f"The wheel of config/wheel_on_sand.yaml on the sand bed {length} times as long "
             f"({rows[0]['grains']:,} grains of radii 3.6 and 4.4 mm; the same 12 cm cross-section), driven "
             f"{travel:g} m at each slip, one substep a step (more only where the fastest closing speed asks "
             "for it: the `substeps` the JSON rows give are the last); means over the second half of the "
             f"travel ± their standard error from {BLOCKS} block means; `vs smallest dt`: the difference and, "
             "in brackets, it over the two runs' combined standard error (beyond ±2 the step likely moved "
             "it; runs from one bed are not independent, so the combined error is approximate).", "",
             "`loop`: `waits` reads each control period's wrench before it launches the next, `ahead` "
             "launches the next first (the host's work overlaps the device's; the height acts on a wrench "
             "one period older). The reference is the smallest dt's `waits` run.", "",
             "| dt (s) | loop | slip | RTF | steps/s | " + " | ".join(label for _, label, *_ in MEASURES)
             + " | " + " | ".join(f"{label} vs smallest dt" for _, label, *_ in MEASURES) + " |",
             "|---:|---|---:|---:|---:|" + "---:|" * (2 * len(MEASURES))]
    for r, d in zip(rows, diffs):
        cells = [f"{r[k] * f:{spec}} ± {r[k + '_se'] * f:{spec}}" for k, _, f, spec in MEASURES]
        vs = ["—" if d["reference"] else
              f"{d[k] * f:+{spec}} ({d[k + '_z']:+.1f})" for k, _, f, spec in MEASURES]
        lines.append(f"| {r['dt']:g} | {r.get('loop', 'waits')} | {r['slip']:g} | {r['rtf']:.3g} | "
                     f"{r['steps_per_s']:.3g} | " + " | ".join(cells) + " | " + " | ".join(vs) + " |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m impetus_ros.bench.wheel_realtime", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--length", type=int, default=LENGTH,
                    help="the bed this many times as long (terramechanics --length)")
    ap.add_argument("--dts", type=float, nargs="+", default=list(DTS))
    ap.add_argument("--slips", type=float, nargs="+", default=list(SLIPS))
    ap.add_argument("--loops", nargs="+", choices=LOOPS, default=list(LOOPS),
                    help="control loops to run at each dt (see above)")
    ap.add_argument("--travel", type=float, default=TRAVEL, help="m the wheel drives")
    ap.add_argument("--sink-time", type=float, default=tm.SINK_TIME, help=argparse.SUPPRESS)
    ap.add_argument("--device", default=None)
    ap.add_argument("--beds", type=Path, default=Path("output/beds"))
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    if args.length < 1:
        ap.error(f"--length: must be a whole number >= 1, got {args.length}")
    for dt in args.dts:
        if not (math.isfinite(dt) and dt > 0):
            ap.error(f"--dts: each must be a positive number of seconds, got {dt:g}")
    for s in args.slips:
        if not 0.0 <= s < 1.0:
            ap.error(f"--slips: each must be in [0, 1), got {s:g}")
    if not (math.isfinite(args.sink_time) and args.sink_time > 0):
        ap.error(f"--sink-time: must be a positive number of seconds, got {args.sink_time:g}")
    room = tm.wheel_room(args.length)
    if not (math.isfinite(args.travel) and 0 < args.travel <= room):
        ap.error(f"--travel: must be in (0, {room:.3g}] m (the bed ahead of the wheel at --length "
                 f"{args.length}), got {args.travel:g}")
    device = bench_device(args.device)
    import warp as wp
    card = "cpu" if device == "cpu" else wp.get_device(device).name
    bed = tm.bed_for(1.0, args.beds, device, length=args.length)
    dts = sorted(args.dts)
    world = wheel_world(bed, args.length, dts[0], device)  # the smallest dt is stable if any is
    limit = world.stable_dt()
    for dt in dts:  # every dt runs as one substep: refused before any run, not after some
        if dt > limit:
            ap.error(f"--dts: {dt:g} s exceeds the stable limit {limit:.3g} s of one substep of this sand")
    rows = []
    for dt in dts:
        if world is None:
            world = wheel_world(bed, args.length, dt, device)
        for loop in args.loops:
            rows += run_dt(world, args.slips, args.travel, args.sink_time, loop)
        world = None  # its device memory goes before the next one is made
    diffs = against_reference(rows)
    command = ("python -m impetus_ros.bench.wheel_realtime " + " ".join(sys.argv[1:] if argv is None else argv)).strip()
    lines = report(card, command, rows, diffs, args.length, args.travel)
    print("\n".join(lines))
    from .source_commit import source_commit
    write_results(args.out, "wheel_realtime", device, card, rows, lines, commit=source_commit(),
                  length=args.length, travel=args.travel, command=command, against_smallest_dt=diffs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
