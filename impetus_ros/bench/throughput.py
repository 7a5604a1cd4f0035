"""Throughput: particle-steps per second, ours beside Warp's own example_dem.py kernels.

    python -m impetus_ros.bench.throughput [--device cuda] [--sizes 10000 100000 1000000]

Same particle count, same particle (contact) radius, same lattice start, same device, same
process. Warp's example rebuilds its hash grid once per 64 substeps with a 5r query radius (a
neighbour "skin"); it is run both that way and rebuilt every step like ours, and the ratio
ours / warp is printed for each. Our rows also show what leaving passes out saves: the same
scene with and without planes, control sphere and friction. Results go to
impetus_ros/bench/results/throughput_<device>.{md,json}.
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.physics import World, load_scene

RESULTS = Path(__file__).parent / "results"
RADIUS = 0.01


def lattice(n: int, radius: float, seed: int = 42) -> np.ndarray:
    """~n centres on a cubic lattice of spacing 2r with 0.1 r jitter (as example_dem does)."""
    side = int(round(n ** (1 / 3)))
    dims = (side, side, max(1, n // (side * side)))
    idx = np.indices(dims).reshape(3, -1).T[:n]
    rng = np.random.default_rng(seed)
    return (idx * 2 * radius + radius + rng.random(idx.shape) * 0.1 * radius).astype(np.float64)


def scene(points, solver, grid, planes=True, ball=True, friction=True, device="cpu"):
    lo, hi = points.min(axis=0), points.max(axis=0)
    world = {"dt": 1e-4, "solver": solver, "grid": grid, "device": device}
    if grid == "slots":  # fixed grid sized to the domain, with room for the pile to spread
        cell = 2 * RADIUS
        margin = np.array([hi[0] - lo[0] + 0.3, hi[1] - lo[1] + 0.3, 4 * cell])  # 3x as wide
        dims = [int(np.ceil((h - l + 2 * m) / cell)) for l, h, m in zip(lo, hi, margin)]
        world["slots_grid"] = {"dims": dims, "lower": (lo - margin).tolist(), "cell_size": cell,
                               "slots_per_cell": 4}
    s = {"world": world,
         "material": {"restitution": 0.5, "friction": 0.3 if friction else 0.0, "stiffness": 2e3},
         "particles": []}
    if planes:
        s["planes"] = [{"normal": [0, 0, 1], "offset": 0.0}]
    if ball:
        top = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2] + 5.5 * RADIUS]  # resting on top
        s["control_sphere"] = {"position": top, "radius": 5 * RADIUS}
    return load_scene(s).with_particles(points, RADIUS)


def timed(step, sync, min_time: float, max_steps: int) -> tuple[int, float]:
    step(1)  # compile/load kernels, first grid build
    sync()
    steps, t0 = 0, time.perf_counter()
    batch = 1
    while True:
        step(batch)
        steps += batch
        sync()
        wall = time.perf_counter() - t0
        if wall >= min_time or steps >= max_steps:
            return steps, wall
        batch = min(batch * 2, max_steps - steps)


def run_ours(points, device, cfg, min_time, max_steps):
    w = World.from_scene(scene(points, device=device, **cfg))
    steps, wall = timed(w.step, lambda: wp.synchronize_device(device), min_time, max_steps)
    return {"stages": " -> ".join(w.stages), "steps": steps, "wall": wall,
            "dropped": w.stats()["dropped_particles"]}


def run_warp_example(points, device, rebuild_every, min_time, max_steps):
    """example_dem's apply_forces + integrate kernels, its constants, z-up swapped to its y-up."""
    from warp.examples.core import example_dem as ex

    with wp.ScopedDevice(device):
        pts = points[:, [0, 2, 1]].astype(np.float32)  # its ground is y = 0
        x = wp.array(pts, dtype=wp.vec3)
        v = wp.zeros_like(x)
        f = wp.zeros_like(x)
        grid = wp.HashGrid(128, 128, 128)
        cell = RADIUS * 5.0
        count = [0]

        def step(n):
            for _ in range(n):
                if count[0] % rebuild_every == 0:
                    grid.build(x, cell)
                wp.launch(ex.apply_forces, dim=len(x),
                          inputs=[grid.id, x, v, f, RADIUS, 8000.0, 2.0, 1.0, 100000.0])
                wp.launch(ex.integrate, dim=len(x),
                          inputs=[x, v, f, (0.0, -9.8, 0.0), 1e-4, 64.0])
                count[0] += 1

        steps, wall = timed(step, lambda: wp.synchronize_device(device), min_time, max_steps)
    return {"stages": f"grid_build every {rebuild_every} -> apply_forces -> integrate",
            "steps": steps, "wall": wall, "dropped": 0}


CONFIGS = [  # (label, kwargs for our scene)
    ("dem sorted", dict(solver="dem", grid="sorted")),
    ("dem slots", dict(solver="dem", grid="slots")),
    ("impulse sorted", dict(solver="impulse", grid="sorted")),
    ("impulse slots", dict(solver="impulse", grid="slots")),
    ("dem sorted, no friction", dict(solver="dem", grid="sorted", friction=False)),
    ("dem sorted, particles only", dict(solver="dem", grid="sorted", planes=False, ball=False,
                                        friction=False)),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None, help="cpu | cuda | cuda:N (default: cuda if present)")
    ap.add_argument("--sizes", type=int, nargs="+", default=None)
    ap.add_argument("--min-time", type=float, default=None, help="seconds per measurement")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--from-json", type=Path, default=None, help="only rewrite the md from a json")
    args = ap.parse_args(argv)
    if args.from_json:
        d = json.loads(args.from_json.read_text())
        return write(d["meta"], d["rows"], args.out)
    wp.config.quiet = True
    wp.init()
    device = args.device or ("cuda:0" if wp.get_cuda_device_count() else "cpu")
    cuda = device.startswith("cuda")
    sizes = args.sizes or ([10_000, 100_000, 1_000_000, 4_000_000] if cuda else [1000, 4000, 16000])
    min_time = args.min_time or (1.0 if cuda else 0.5)
    card = wp.get_device(device).name
    print(f"device: {device} ({card}); warp {wp.__version__}; particle radius {RADIUS} m, "
          f"lattice spacing 2r, dt 1e-4 s")
    rows = []
    for n in sizes:
        points = lattice(n, RADIUS)
        n = len(points)
        base = {}
        for label, rebuild in (("warp example_dem (grid every step)", 1),
                               ("warp example_dem (as shipped: grid every 64)", 64)):
            r = run_warp_example(points, device, rebuild, min_time, 4000)
            base[rebuild] = n * r["steps"] / r["wall"]
            rows.append({"n": n, "config": label, **r, "pps": base[rebuild]})
            print(f"N={n:>8d}  {label:46s} {base[rebuild]:10.3e} particle-steps/s")
        for label, cfg in CONFIGS:
            r = run_ours(points, device, cfg, min_time, 4000)
            pps = n * r["steps"] / r["wall"]
            rows.append({"n": n, "config": label, **r, "pps": pps,
                         "vs_warp_each_step": pps / base[1], "vs_warp_as_shipped": pps / base[64]})
            print(f"N={n:>8d}  {label:46s} {pps:10.3e} particle-steps/s  x{pps / base[1]:.2f} "
                  f"(vs rebuilt each step)  x{pps / base[64]:.2f} (vs as shipped)"
                  + (f"  dropped {r['dropped']}" if r["dropped"] else ""))
    meta = {"device": device, "card": card, "warp": wp.__version__, "host": platform.node(),
            "date": time.strftime("%Y-%m-%d %H:%M"), "radius": RADIUS, "dt": 1e-4}
    write(meta, rows, args.out)


def write(meta, rows, out: Path):
    card, device = meta["card"], meta["device"]
    tag = "cpu" if device == "cpu" else card.replace(" ", "_")
    out.mkdir(parents=True, exist_ok=True)
    (out / f"throughput_{tag}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = [f"Throughput on **{card}** ({device}), warp {meta['warp']}, {meta['date']}. "
             "particle-steps/s (higher is better); ratio = ours / Warp's example_dem kernels "
             "(same N, radius, lattice, device, process). `dropped`: particles the slots grid "
             "lost at the end of the run (its speed then covers fewer contacts).", "",
             "| N | configuration | stages | particle-steps/s | vs warp (grid every step) | "
             "vs warp (as shipped) | dropped |", "|---:|---|---|---:|---:|---:|---:|"]
    for r in rows:
        ratio = lambda k: f"{r[k]:.2f}" if k in r else "1 (baseline)"  # noqa: E731
        lines.append(f"| {r['n']} | {r['config']} | `{r['stages']}` | {r['pps']:.3e} | "
                     f"{ratio('vs_warp_each_step')} | {ratio('vs_warp_as_shipped')} | {r['dropped']} |")
    (out / f"throughput_{tag}.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / f'throughput_{tag}.md'}")


if __name__ == "__main__":
    main()
