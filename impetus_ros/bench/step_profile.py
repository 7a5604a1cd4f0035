"""Where a step's time goes: GPU time per kernel (Warp's CUDA activity timing), the wall time of
a step call, and the fraction of the card's copy bandwidth the step achieves.

    python -m impetus_ros.bench.step_profile [--device cuda] [--sizes 10000 1000000] [--frames 8]

Scenes are the throughput benchmark's (the same lattice pile, r = 1 cm, dt = 1e-4 s): "full" is
dem/sorted with a floor, the control ball and friction; "particles" has only particle contacts;
"full_ungraphed": the new step without graphs, so each kernel is timed.
Each run steps one untimed 64-step frame, then ``--frames`` frames under the timer.

Bandwidth: the bytes the step moves per particle are those of its own state (read, written:
position, velocity, spin, orientation, contact count and the per-particle constants), times
particle-steps/s, over the rate of a same-run copy kernel (read + write of a 256 MB array).
Neighbour reads are not counted, so this is a floor on the traffic, as a fraction of the card.
CPU runs report wall times only (the timer sees only CUDA work).
"""
from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import warp as wp

from impetus_ros.physics import World
from impetus_ros.physics.world import LaunchSettings

from .bandwidth import copy_bandwidth, state_bytes
from .results_files import bench_device, write_results
from .source_commit import source_commit
from .throughput import RADIUS, SUBSTEPS, lattice, scene

RESULTS = Path(__file__).parent / "results"
FULL = dict(solver="dem", grid="sorted")
PARTICLES = dict(solver="dem", grid="sorted", planes=False, ball=False, friction=False)
CONFIGS = {"full": (FULL, None), "particles": (PARTICLES, None),  # (scene, launch settings)
           # the new step's kernels one by one (a graph's replay is timed only as a whole)
           "full_ungraphed": (FULL, LaunchSettings(graphs=False))}


def profile(world: World, frames: int, cuda: bool) -> dict:
    world.step(SUBSTEPS)
    wp.synchronize_device(world.device)
    if cuda:
        wp.timing_begin(cuda_filter=wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN | wp.TIMING_MEMCPY
                        | wp.TIMING_MEMSET | wp.TIMING_GRAPH)
    t0 = time.perf_counter()
    for _ in range(frames):
        world.step(SUBSTEPS)
    wp.synchronize_device(world.device)
    wall = time.perf_counter() - t0
    per = defaultdict(lambda: [0, 0.0])
    if cuda:
        for r in wp.timing_end():
            per[r.name][0] += 1
            per[r.name][1] += r.elapsed  # ms
    steps = frames * SUBSTEPS
    kernels = sorted(({"name": k, "calls_per_step": c / steps, "us_per_step": 1e3 * ms / steps}
                      for k, (c, ms) in per.items()), key=lambda d: -d["us_per_step"])
    return {"us_per_step": 1e6 * wall / steps, "pps": world.count * steps / wall,
            "gpu_us_per_step": sum(k["us_per_step"] for k in kernels), "kernels": kernels,
            "substeps": world.substeps, "stages": " -> ".join(world.stages)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    device = bench_device(args.device)
    cuda = device.startswith("cuda")
    card = wp.get_device(device).name
    sizes = args.sizes or ([10_000, 100_000, 1_000_000] if cuda else [4000])
    bw = copy_bandwidth(device) if cuda else None
    print(f"device: {device} ({card}); warp {wp.__version__}"
          + (f"; copy kernel {bw / 1e12:.2f} TB/s" if bw else ""))
    rows = []
    for n in sizes:
        points = lattice(n, RADIUS)
        for label in args.configs:
            cfg, launch = CONFIGS[label]
            w = World.from_scene(scene(points, device=device, **cfg), launch=launch)
            r = profile(w, args.frames, cuda)
            r.update(n=len(points), config=label, bytes_per_particle=state_bytes(w))
            if bw:
                r["bandwidth_fraction"] = r["pps"] * r["bytes_per_particle"] / bw
            rows.append(r)
            frac = f", {100 * r['bandwidth_fraction']:.1f}% of copy bandwidth" if bw else ""
            print(f"N={r['n']:>8d} {label:10s} {r['us_per_step']:9.1f} us/step wall "
                  f"({r['pps']:.3e} p-steps/s{frac}); GPU {r['gpu_us_per_step']:.1f} us/step; "
                  f"substeps {r['substeps']}")
            for k in r["kernels"][:8]:
                print(f"      {k['us_per_step']:9.1f} us  x{k['calls_per_step']:.2f}  {k['name']}")
    lines = [f"Step profile on **{card}** ({device}), warp {wp.__version__}, commit {source_commit()}, "
             f"{time.strftime('%Y-%m-%d %H:%M')}. {args.frames} frames of {SUBSTEPS} steps after one "
             "untimed frame; GPU time per kernel from Warp's CUDA activity timer."
             + (f" Copy kernel: {bw / 1e12:.2f} TB/s." if bw else ""), "",
             "| N | scene | wall us/step | particle-steps/s | GPU us/step | of copy bandwidth "
             "| top kernels (us/step) |",
             "|---:|---|---:|---:|---:|---:|---|"]
    for r in rows:
        top = "; ".join(f"{k['name']} {k['us_per_step']:.1f}" for k in r["kernels"][:4])
        frac = f"{100 * r['bandwidth_fraction']:.2f}%" if "bandwidth_fraction" in r else "-"
        lines.append(f"| {r['n']} | {r['config']} | {r['us_per_step']:.1f} | {r['pps']:.3e} | "
                     f"{r['gpu_us_per_step']:.1f} | {frac} | {top} |")
    write_results(args.out, "step_profile", device, card, rows, lines, warp=wp.__version__,
                  commit=source_commit(), copy_bandwidth=bw)


if __name__ == "__main__":
    main()
