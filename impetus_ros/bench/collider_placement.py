"""What the step's collider code costs inlined and out of line (collider_calls.py), the figures
its AUTO rule rests on: bed_rate's stirred bed with its sphere stirrer alone (`sphere`), and with a
box, a capsule, a cylinder and a mesh parked over the bed as well (`shaped`: their distance code
compiled into the step, none of them touched), each stepped with the collider code inlined and out
of line, the four alternated ``--repeats`` times in one run.

    python -m impetus_ros.bench.collider_placement --sizes 1000000 [--beds DIR] [--steps 1024]
        [--repeats 2] [--device cuda] [--out DIR]

The bed is bed_rate's (peers/bed_rate.py: its grains, sand, box, dt and stirrer, moving from the
warm-up on), from the settled grains in ``--beds`` (``bed_rate --engine settle``) or, without, from
the lattice. Each row: one untimed warm chunk, then --steps steps in chunks of bed_rate.CHUNK, each
synchronised, their wall time summed; the table gives each row's fastest repeat, and what AUTO
picks for that scene. On the CPU the two placements step the same bits (the table says whether
they did); on CUDA they may part by round-off.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.physics import World
from impetus_ros.physics.collider_calls import AUTO
from impetus_ros.physics.world import LaunchSettings

from .colliders_throughput import shape
from .peers import bed_rate as br
from .results_files import bench_device, write_results
from .source_commit import source_commit

RESULTS = Path(__file__).parent / "results"
SCENES = ("sphere", "shaped")
PARKED_KINDS = ("box", "capsule", "cylinder", "mesh")
PARKED_HEIGHT = 2.0  # m over the floor: far above any bed bed_rate builds
PLACEMENTS = (("inlined", False), ("out of line", True))


def parked_colliders(scene: str) -> tuple:
    if scene == "sphere":
        return ()
    return tuple({"name": kind, "shape": shape(kind), "position": [0.2 * k, 0.0, PARKED_HEIGHT], "mode": "static"}
                 for k, kind in enumerate(PARKED_KINDS))


def world(b: br.Bed, scene: str, device: str, out_of_line=AUTO) -> World:
    w = World.from_scene(br.ours_scene(b, device, parked_colliders(scene)),
                         launch=LaunchSettings(colliders_out_of_line=out_of_line))
    w.set_collider_pose("stirrer", b.stirrer_start(w.positions().astype(np.float64)),
                        velocity=b.stirrer.velocity, angular_velocity=(0, 0, 0))
    return w


def run_row(b: br.Bed, scene: str, placement: str, device: str) -> dict:
    sync = lambda: wp.synchronize_device(device)  # noqa: E731
    w = world(b, scene, device, dict(PLACEMENTS)[placement])
    br.step_chunks(w, br.CHUNK, sync)
    built = w.stats()["neighbour_rebuilds"]
    wall = 0.0
    for _ in range(b.steps // br.CHUNK):
        t0 = time.perf_counter()
        w.step(br.CHUNK)
        sync()
        wall += time.perf_counter() - t0
    st = w.stats()
    row = {"n": b.count, "scene": scene, "placement": placement, "kinds": list(w.model.colliders.kinds),
           "steps": b.steps, "wall_s": wall, "us_per_step": 1e6 * wall / b.steps,
           "sphere_steps_per_s": b.count * b.steps / wall, "rebuilds": st["neighbour_rebuilds"] - built,
           "contacts_per_grain": st["contacts"] / b.count,
           "out_of_line": w.solver.colliders_out_of_line(w.stepper.a),
           "positions_sha": _digest(w.positions())}
    del w
    return row


def _digest(x: np.ndarray) -> str:
    import hashlib
    return hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()[:16]


def auto_picks(b: br.Bed, scene: str, device: str) -> bool:
    w = world(b, scene, device)  # (the placement is picked as the world is built)
    return w.solver.colliders_out_of_line(w.stepper.a)


def table(rows: list, autos: dict) -> list[str]:
    lines = ["| N | colliders | placement | us / step (fastest) | sphere-steps/s | AUTO picks | rebuilds | "
             "contacts / grain | same positions as inlined |",
             "|---:|---|---|---:|---:|---|---:|---:|---|"]
    for n in sorted({r["n"] for r in rows}):
        for scene in SCENES:
            inlined = None
            for placement, _ in PLACEMENTS:
                mine = [r for r in rows if r["n"] == n and r["scene"] == scene and r["placement"] == placement]
                best = min(mine, key=lambda r: r["us_per_step"])
                if inlined is None:
                    inlined = best
                same = "—" if best is inlined else ("yes" if all(
                    r["positions_sha"] == inlined["positions_sha"] for r in mine) else "no")
                auto = "out of line" if autos[(n, scene)] else "inlined"
                lines.append(f"| {n} | {scene}: {', '.join(best['kinds'])} | {placement} | {best['us_per_step']:.1f} | "
                             f"{best['sphere_steps_per_s']:.3e} | {auto} | {best['rebuilds']} | "
                             f"{best['contacts_per_grain']:.2f} | {same} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000])
    ap.add_argument("--beds", type=Path, default=None, help="settled beds (bed_rate --engine settle)")
    ap.add_argument("--steps", type=int, default=1024, help=f"timed steps (a multiple of {br.CHUNK})")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--device", default=None)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    if args.steps <= 0 or args.steps % br.CHUNK:
        ap.error(f"--steps: a positive multiple of {br.CHUNK}")
    if args.repeats < 1:
        ap.error("--repeats: at least 1")
    starts = {n: br.load_start(args.beds, n) if args.beds is not None else None for n in args.sizes}
    device = bench_device(args.device)
    card = wp.get_device(device).name
    rows, autos = [], {}
    for n in args.sizes:
        b = br.bed(n, "stirred", br.DT, args.steps, 0.0, warm_steps=br.CHUNK, start=starts[n])
        for scene in SCENES:
            autos[(b.count, scene)] = auto_picks(b, scene, device)
        for _ in range(args.repeats):
            for scene in SCENES:
                for placement, _ in PLACEMENTS:
                    rows.append(run_row(b, scene, placement, device))
                    r = rows[-1]
                    print(f"N={n} {scene:6s} {placement:11s} {r['us_per_step']:.1f} us/step "
                          f"({r['sphere_steps_per_s']:.3e} sphere-steps/s) rebuilds {r['rebuilds']}", flush=True)
    lines = [f"The step's collider code inlined and out of line on **{card}** ({device}), warp {wp.__version__}, "
             f"commit {source_commit()}, {time.strftime('%Y-%m-%d %H:%M')}; bed_rate's stirred bed from "
             f"{'the settled beds of ' + str(args.beds) if args.beds else 'the lattice'}; {args.steps} timed steps "
             f"of {br.DT:g} s, {args.repeats} repeats alternated in one run "
             "(`python -m impetus_ros.bench.collider_placement`; its docstring has the protocol).", "",
             *table(rows, autos)]
    write_results(args.out, "collider_placement", device, card, rows, lines, warp=wp.__version__,
                  commit=source_commit(), steps=args.steps, repeats=args.repeats,
                  autos=[{"n": n, "scene": s, "out_of_line": v} for (n, s), v in autos.items()])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
