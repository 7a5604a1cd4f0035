"""The cost of rigidity: a granular bed with rigid boxes in it, beside the same scene with the
boxes' spheres as loose particles.

    python -m impetus_ros.bench.bodies_throughput [--device cuda] [--grains 100000] [--boxes 1000]

Both runs hold the same spheres at the start: a lattice of grains (radius r = 1 cm, spacing
2.1 r, on the floor inside four walls) and, above it, boxes of 3 x 3 x 3 spheres of radius r (each
sphere has the box's mass / 27, the grains' density). In the rigid run the boxes are bodies; in
the loose run their spheres are particles of the same radius and mass, so they fall apart.
Same dt (1e-4 s), same steps, same device, one process; the first step (compile, initial contact
count) is outside the timing. Sphere-steps per second count every sphere (grains and box spheres)
in both, so the ratio is the price of the body passes (force gathering with atomics, integration,
placing the spheres), not of a different amount of work.

Results go to impetus_ros/bench/results/bodies_throughput_<device>.{md,json}.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.physics import World
from impetus_ros.physics.scene.particles import block_positions

from .results_files import bench_device, time_steps, write_results

RESULTS = Path(__file__).parent / "results"
R = 0.01
DT = 1e-4
SPACING = 2.1 * R
BOX_EDGE = 6 * R  # 3 spheres of radius r per edge
DENSITY = 1000.0


def footprint(grains: int) -> float:
    """Half-width of a square bed about 10 layers deep holding this many grains."""
    per_layer = grains / 10
    return 0.5 * math.sqrt(per_layer) * SPACING


def scene(grains: int, boxes: int, rigid: bool) -> dict:
    half = footprint(grains)
    layers = math.ceil(grains / (2 * half / SPACING) ** 2)
    lower, upper = [-half, -half, R], [half, half, R + layers * SPACING]
    bed = block_positions(np.array(lower), np.array(upper), R, SPACING, 0.05, np.random.default_rng(1))[:grains]
    per_side = math.ceil(math.sqrt(boxes / 2))  # two layers of boxes above the bed
    step = BOX_EDGE + 2 * R
    xy = (np.arange(per_side) - 0.5 * (per_side - 1)) * step
    z0 = upper[2] + BOX_EDGE
    centres = np.array([[x, y, z0 + k * step] for k in range(2) for x in xy for y in xy])[:boxes]
    box_mass = DENSITY * 4.0 / 3.0 * math.pi * R ** 3 * 27
    walls = half + 2 * R + 0.5 * per_side * step
    s = {"world": {"dt": DT, "solver": "dem", "neighbours": "verlet_list", "precision": "float32"},
         "material": {"restitution": 0.3, "friction": 0.4, "stiffness": 2e3, "density": DENSITY},
         "planes": [{"normal": [0, 0, 1]}] + [{"normal": n, "offset": walls} for n in
                                              ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0])],
         "particles": [{"position": p.tolist(), "radius": R} for p in bed]}
    if rigid:
        s["bodies"] = [{"box": {"size": [BOX_EDGE] * 3, "sphere_radius": R}, "position": c.tolist(),
                        "mass": box_mass} for c in centres]
    else:  # the same spheres, loose: a 3 x 3 x 3 lattice of spacing 2 r about each centre
        offsets = (np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3) - 1) * 2 * R
        s["particles"] += [{"position": (c + o).tolist(), "radius": R, "mass": box_mass / 27}
                           for c in centres for o in offsets]
    return s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--grains", type=int, default=None, help="default: 100000 on CUDA, 10000 on the CPU")
    ap.add_argument("--boxes", type=int, default=None, help="default: 1000 on CUDA, 100 on the CPU")
    ap.add_argument("--steps", type=int, default=None, help="default: 1000 on CUDA, 100 on the CPU")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    device = bench_device(args.device)
    gpu = device != "cpu"
    grains = args.grains or (100_000 if gpu else 10_000)
    boxes = args.boxes or (1000 if gpu else 100)
    steps = args.steps or (1000 if gpu else 100)
    card = wp.get_device(device).name
    rows = []
    for rigid in (True, False):
        w = World.from_scene(scene(grains, boxes, rigid), device=device)
        spheres = w.count + w.body_spheres()["position"].shape[0]
        wall = time_steps(w, steps)
        finite = bool(np.isfinite(w.positions()).all() and np.isfinite(w.body_state()["position"]).all())
        rows.append({"run": "rigid boxes" if rigid else "loose spheres", "grains": grains, "boxes": boxes,
                     "spheres": spheres, "steps": steps, "substeps": w.substeps, "wall_s": wall,
                     "sphere_steps_per_s": spheres * steps / wall, "us_per_step": 1e6 * wall / steps,
                     "stages": " -> ".join(w.stages), "finite": finite})
        print(f"{rows[-1]['run']:14s} {spheres:8d} spheres  {rows[-1]['us_per_step']:10.1f} us/step  "
              f"{rows[-1]['sphere_steps_per_s']:.3g} sphere-steps/s  substeps {w.substeps}  finite {finite}",
              flush=True)
    ratio = rows[0]["sphere_steps_per_s"] / rows[1]["sphere_steps_per_s"]
    print(f"rigid / loose: {ratio:.3f}")
    date = time.strftime("%Y-%m-%d %H:%M")
    lines = [f"The cost of rigidity on **{card}** ({device}), {date}: {grains:,} grains and "
             f"{boxes:,} boxes of 27 spheres, {steps} steps of {DT:g} s (see bodies_throughput.py).", "",
             "| run | spheres | substeps | us / step | sphere-steps / s | finite | stages |",
             "|---|---:|---:|---:|---:|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['spheres']:,} | {r['substeps']} | {r['us_per_step']:.1f} | "
                     f"{r['sphere_steps_per_s']:.3g} | {r['finite']} | {r['stages']} |")
    lines += ["", f"Rigid boxes run at **{ratio:.3f}x** the loose spheres' rate."]
    write_results(args.out, "bodies_throughput", device, card, rows, lines, date=date, ratio=ratio)


if __name__ == "__main__":
    main()
