"""What the sand bed's step costs, part by part: bed_rate's resting bed stepped as it is and with
one thing changed at a time, each row with what the step walks (list candidates and contacts per
grain, rebuilds), so a gap between the bed and the throughput pile is pinned on its cause.

    python -m impetus_ros.bench.bed_cost --sizes 1000000 [--beds DIR] [--steps 1024]
        [--variants bed floor no_rolling no_friction lattice] [--profile] [--out DIR]

The bed is bed_rate's (peers/bed_rate.py: its grains, sand, box and dt), from the settled grains
in ``--beds`` (``bed_rate --engine settle``) or, without, from the lattice. Variants:
  bed          as bed_rate steps it (hertz_mindlin, mu 0.5, mu_r 0.05, the floor and four walls)
  floor        the floor only, no walls
  no_rolling   rolling friction 0 (the tangential spring still kept)
  no_friction  friction and rolling friction 0: no contact history at all
  linear       the linear law at the stiffness whose contact lasts as long as Hertz's at 0.1 m/s
  lattice      the bed's law from the unsettled lattice (the throughput pile's packing)
Each row: one untimed warm chunk, then --steps steps in chunks of bed_rate.CHUNK, each
synchronised, their wall time summed (as bed_rate times them). ``--profile`` adds, per variant,
the GPU time of each kernel over a frame of ungraphed steps (step_profile.profile).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import warp as wp

from impetus_ros.physics import World
from impetus_ros.physics.contact_law import hertz_moduli
from impetus_ros.physics.world import LaunchSettings

from .peers import bed_rate as br
from .results_files import bench_device, write_results
from .step_profile import profile as kernel_profile
from .source_commit import source_commit
from .validation.impacts import hertz

RESULTS = Path(__file__).parent / "results"
VARIANTS = ("bed", "floor", "no_rolling", "no_friction", "linear", "lattice")
HERTZ_SPEED = 0.1  # m/s: the impact speed at which the linear variant's contact lasts as Hertz's


def linear_stiffness(material: dict, radius: float) -> float:
    """The linear spring whose half-period pi sqrt(m*/k) equals Hertz's contact time for two
    grains meeting at HERTZ_SPEED."""
    e_star = hertz_moduli(material["youngs_modulus"], material["poisson_ratio"])["e_pair"]
    m_star = 0.5 * br.sphere_mass(material["density"], radius)
    t_hertz = hertz(m_star, 0.5 * radius, e_star, HERTZ_SPEED)["t_c"]
    return m_star * (math.pi / t_hertz) ** 2


def variant_scene(b: br.Bed, variant: str, device: str):
    scene = br.ours_scene(b, device)
    if variant == "floor":
        scene = dataclasses.replace(scene, planes=scene.planes[:1])
    elif variant == "no_rolling":
        scene = dataclasses.replace(scene, rolling_friction=0.0)
    elif variant == "no_friction":
        scene = dataclasses.replace(scene, rolling_friction=0.0, friction=0.0)
    elif variant == "linear":
        scene = dataclasses.replace(scene, contact_model="linear",
                                    stiffness=linear_stiffness(b.material, b.radius))
    return scene


def listed(world: World) -> tuple[float, int, int]:
    """(mean list candidates a grain, the most, grains with more than the list holds)."""
    nb = world.solver.neighbours
    c = nb.count.numpy()[:world.count]
    return float(c.mean()), int(c.max()), int((c > nb.capacity).sum())


def run_variant(n: int, variant: str, beds: Path | None, steps: int, device: str, profile: bool) -> dict:
    start = None if variant == "lattice" else br.load_start(beds, n)
    b = br.bed(n, "resting", br.DT, steps, 0.0, warm_steps=br.CHUNK, start=start)
    cuda = device != "cpu"
    sync = lambda: wp.synchronize_device(device)  # noqa: E731
    w = World.from_scene(variant_scene(b, variant, device))
    br.step_chunks(w, b.warm_steps, sync)
    built = w.stats()["neighbour_rebuilds"]
    wall = 0.0
    for _ in range(steps // br.CHUNK):
        t0 = time.perf_counter()
        w.step(br.CHUNK)
        sync()
        wall += time.perf_counter() - t0
    st = w.stats()
    mean_listed, most_listed, over = listed(w)
    row = {"n": b.count, "variant": variant, "steps": steps, "wall_s": wall,
           "sphere_steps_per_s": b.count * steps / wall, "substeps": w.substeps,
           "rebuilds": st["neighbour_rebuilds"] - built, "listed_per_grain": mean_listed,
           "most_listed": most_listed, "capacity": w.solver.neighbours.capacity, "over_capacity": over,
           "contacts_per_grain": st["contacts"] / b.count,
           "kinetic_energy_per_grain": st["kinetic_energy"] / b.count,
           "history_overflow": st["history_overflow"], "kernels": []}
    if profile and cuda:
        plain = World.from_scene(variant_scene(b, variant, device), launch=LaunchSettings(graphs=False))
        br.step_chunks(plain, b.warm_steps, sync)
        row["kernels"] = kernel_profile(plain, 1, cuda)["kernels"]
        del plain
    del w
    return row


def row_line(r: dict) -> str:
    top = "; ".join(f"{k['name'][:40]} {k['us_per_step']:.1f}us x{k['calls_per_step']:.2f}" for k in r["kernels"][:5])
    return (f"N={r['n']} {r['variant']:11s} {r['sphere_steps_per_s']:.3e} sphere-steps/s substeps={r['substeps']} "
            f"rebuilds={r['rebuilds']} listed={r['listed_per_grain']:.2f} (most {r['most_listed']}, "
            f"{r['over_capacity']} over {r['capacity']}) contacts={r['contacts_per_grain']:.2f} "
            f"KE={r['kinetic_energy_per_grain']:.2g} J" + (f" | {top}" if top else ""))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000])
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--beds", type=Path, default=None, help="settled beds (bed_rate --engine settle)")
    ap.add_argument("--steps", type=int, default=1024, help=f"timed steps (a multiple of {br.CHUNK})")
    ap.add_argument("--profile", action="store_true", help="also each kernel's GPU time (CUDA)")
    ap.add_argument("--device", default=None)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    if args.steps <= 0 or args.steps % br.CHUNK:
        ap.error(f"--steps: a positive multiple of {br.CHUNK}")
    for n in args.sizes:  # a missing bed is said before any work
        if args.beds is not None:
            br.load_start(args.beds, n)
    device = bench_device(args.device)
    card = wp.get_device(device).name
    rows = []
    for n in args.sizes:
        for v in args.variants:
            rows.append(run_variant(n, v, args.beds, args.steps, device, args.profile))
            print(row_line(rows[-1]), flush=True)
    lines = [f"bed_rate's resting bed, part by part, on **{card}** ({device}), warp {wp.__version__}, "
             f"commit {source_commit()}, {time.strftime('%Y-%m-%d %H:%M')}; start: "
             f"{'settled beds of ' + str(args.beds) if args.beds else 'the lattice'}; {args.steps} timed steps "
             f"of {br.DT:g} s (`python -m impetus_ros.bench.bed_cost`; its docstring has the variants).", "",
             "| N | variant | sphere-steps/s | / bed | substeps | rebuilds | list candidates / grain (most) "
             "| contacts / grain | KE / grain J | top kernels (us/step) |",
             "|---:|---|---:|---:|---:|---:|---|---:|---:|---|"]
    base = {r["n"]: r["sphere_steps_per_s"] for r in rows if r["variant"] == "bed"}
    for r in rows:
        rel = f"{r['sphere_steps_per_s'] / base[r['n']]:.2f}" if r["n"] in base else "—"
        top = "; ".join(f"{k['name']} {k['us_per_step']:.1f}" for k in r["kernels"][:4]) or "—"
        lines.append(f"| {r['n']} | {r['variant']} | {r['sphere_steps_per_s']:.3e} | {rel} | {r['substeps']} | "
                     f"{r['rebuilds']} | {r['listed_per_grain']:.2f} ({r['most_listed']}) | "
                     f"{r['contacts_per_grain']:.2f} | {r['kinetic_energy_per_grain']:.2g} | {top} |")
    write_results(args.out, "bed_cost", device, card, rows, lines, warp=wp.__version__, commit=source_commit())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
