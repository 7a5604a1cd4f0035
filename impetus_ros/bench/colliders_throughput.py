"""The cost of colliders: a granular bed with 1, 8 and 64 colliders of mixed shapes, and 8 of each
shape alone, beside the same bed without colliders.

    python -m impetus_ros.bench.colliders_throughput [--device cuda] [--grains 100000]

Every run holds a lattice of grains of radius 1 cm on the floor inside four walls and the same
number of timed steps of 1e-4 s on the same device, in one process; the first step is outside
the timing. Colliders are static and stand in the bed on a grid across it (spheres, boxes,
capsules, cylinders, and an 8 cm cube mesh from test/data/cube_mesh.stl); the grains within a
collider's bounding sphere are left out of every run (the one without colliders too), so no
grain starts inside one (an overlap at load would be released at max_separation_speed, and that
speed would raise the substeps: a different amount of work). Rows: microseconds a step, the
substeps, and the ratio to the bed without colliders.

Results go to impetus_ros/bench/results/colliders_throughput_<device>.{md,json}.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.physics import World, load_scene
from impetus_ros.physics.scene.particles import block_positions

from .results_files import bench_device, time_steps, write_results

RESULTS = Path(__file__).parent / "results"
REPO = Path(__file__).resolve().parents[2]
R = 0.01
DT = 1e-4
SPACING = 2.1 * R
KINDS = ("sphere", "box", "capsule", "cylinder", "mesh")


def shape(kind: str) -> dict:
    return {"sphere": {"sphere": {"radius": 0.04}}, "box": {"box": {"size": [0.08, 0.08, 0.08]}},
            "capsule": {"capsule": {"radius": 0.03, "length": 0.04}},
            "cylinder": {"cylinder": {"radius": 0.04, "length": 0.08}},
            "mesh": {"mesh": {"file": str(REPO / "test" / "data" / "cube_mesh.stl"), "scale": 0.8}}}[kind]


BOUND = 0.07  # every shape above fits a sphere of this radius about its centre


def bed(grains: int) -> tuple[dict, float, np.ndarray]:
    half = 0.5 * math.sqrt(grains / 6) * SPACING  # ~6 layers
    layers = math.ceil(grains / (2 * half / SPACING) ** 2)
    top = R + layers * SPACING
    s = {"world": {"dt": DT, "solver": "dem", "neighbours": "verlet_list", "precision": "float32"},
         "material": {"restitution": 0.3, "friction": 0.4, "stiffness": 2e3},
         "planes": [{"normal": [0, 0, 1]}] + [{"normal": n, "offset": half + 2 * R} for n in
                                              ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0])],
         "particles": []}
    points = block_positions(np.array([-half, -half, R]), np.array([half, half, top]), R, SPACING, 0.05,
                             np.random.default_rng(1))
    return s, half, points


def placements(half: float, n: int) -> np.ndarray:
    side = math.ceil(math.sqrt(n))
    xy = (np.arange(side) + 0.5) / side * 2 * half - half
    return np.array([(x, y, 0.06) for x in xy for y in xy][:n]).reshape(-1, 3)


def with_colliders(scene: dict, kinds: list[str], at: np.ndarray) -> dict:
    scene = dict(scene)
    scene["colliders"] = [{"name": f"c{i}", "shape": shape(k), "position": p.tolist(), "mode": "static"}
                          for i, (k, p) in enumerate(zip(kinds, at))]
    return scene


def clear_of(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    keep = np.ones(len(points), dtype=bool)
    for c in centres:
        keep &= np.linalg.norm(points - c, axis=1) > BOUND + R
    return points[keep]


def timed(scene: dict, points: np.ndarray, device: str, steps: int) -> tuple[float, World]:
    w = World(load_scene(scene).with_particles(points, R), device=device)
    return time_steps(w, steps) / steps, w


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--grains", type=int, default=100_000, help="lattice grains before the colliders make room")
    ap.add_argument("--steps", type=int, default=None, help="default: 1000 on CUDA, 20 on the CPU")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    device = bench_device(args.device)
    gpu = device != "cpu"
    grains = args.grains
    steps = args.steps or (1000 if gpu else 20)
    card = wp.get_device(device).name
    base, half, points = bed(grains)
    points = clear_of(points, placements(half, 64))  # room for the most colliders, in every run
    mixed = lambda n: [KINDS[i % len(KINDS)] for i in range(n)]  # noqa: E731
    runs = [("no colliders", [])] + [(f"{n} mixed", mixed(n)) for n in (1, 8, 64)] + \
           [(f"8 {k}", [k] * 8) for k in KINDS]
    rows = []
    for label, kinds in runs:
        at = placements(half, 64)[:: 64 // max(len(kinds), 1)][: len(kinds)]
        per_step, w = timed(with_colliders(base, kinds, at) if kinds else base, points, device, steps)
        rows.append({"run": label, "colliders": len(kinds), "grains": w.count, "us_per_step": 1e6 * per_step,
                     "substeps": w.substeps, "stages": " -> ".join(w.stages),
                     "finite": bool(np.isfinite(w.positions()).all())})
        rows[-1]["ratio"] = rows[-1]["us_per_step"] / rows[0]["us_per_step"]
        print(f"{label:14s} {rows[-1]['us_per_step']:10.1f} us/step  x{rows[-1]['ratio']:.3f}  "
              f"substeps {w.substeps}  {rows[-1]['stages']}",
              flush=True)
    date = time.strftime("%Y-%m-%d %H:%M")
    lines = [f"The cost of colliders on **{card}** ({device}), {date}: {rows[0]['grains']:,} grains, "
             f"{steps} steps of {DT:g} s (see colliders_throughput.py).", "",
             "| run | colliders | us / step | substeps | x no colliders | finite | stages |",
             "|---|---:|---:|---:|---:|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['colliders']} | {r['us_per_step']:.1f} | {r['substeps']} | "
                     f"{r['ratio']:.3f} | {r['finite']} | {r['stages']} |")
    write_results(args.out, "colliders_throughput", device, card, rows, lines, date=date, steps=steps)


if __name__ == "__main__":
    main()
