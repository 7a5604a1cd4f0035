"""The default pile's rate in whichever impetus_ros is on PYTHONPATH, so two commits can be timed
one after the other on one card:

    git archive OLD | tar -x -C /tmp/old
    PYTHONPATH=/tmp/old python impetus_ros/bench/commit_rate.py old 100000 1000000
    PYTHONPATH=$PWD     python impetus_ros/bench/commit_rate.py new 100000 1000000 --cases pile tilted rolling hertz

Run by path, not with -m: the package it times is the one PYTHONPATH names. Each line is a
bench/throughput.py row (the same lattice, 2048 timed steps) with its sanity figures and the
device memory the world holds per particle (CUDA: what Warp's memory pool gave it; CPU: its
arrays, summed). Cases:
  pile     the throughput bench's "dem sorted" row (floor, resting ball, friction 0.3, linear law)
  tilted   the same lattice without the ball under gravity tilted 30 deg: the whole block flows
  rolling  pile with rolling friction 0.1 (needs a commit with rolling resistance)
  hertz    pile with hertz_mindlin, E 5 MPa, nu 0.3, max_separation_speed 1 m/s (idem)
  tilted_rolling  tilted with rolling friction 0.1 (idem)
  two_materials   pile with every other grain of a named copy of the material: the cost of the
                  material table (needs a commit with named materials)
  hertz_rolling   hertz with rolling friction 0.1: the law of the sand scenes (bench/peers)
"""
import argparse
import dataclasses
import math

import numpy as np
import warp as wp

wp.config.quiet = True
from impetus_ros.bench.throughput import RADIUS, lattice, run_world, scene  # noqa: E402
from impetus_ros.physics import World  # noqa: E402
from impetus_ros.physics.model import owning_array  # noqa: E402

TILT = math.radians(30.0)
CASES = ("pile", "tilted", "rolling", "hertz", "tilted_rolling", "two_materials", "hertz_rolling")


def world_for(case: str, points, device: str, launch=None) -> World:
    tilted = case.startswith("tilted")
    s = scene(points, "dem", "sorted", device=device, ball=not tilted)
    if case in ("rolling", "tilted_rolling", "hertz_rolling"):
        s = dataclasses.replace(s, rolling_friction=0.1)
    if case in ("hertz", "hertz_rolling"):
        s = dataclasses.replace(s, contact_model="hertz_mindlin", youngs_modulus=5.0e6,
                                poisson_ratio=0.3, max_separation_speed=1.0)
    if case == "two_materials":
        s = dataclasses.replace(s, materials=(dataclasses.replace(s.material(0), name="copy"),),
                                particle_material=(np.arange(s.count) % 2).astype(np.int32))
    w = World.from_scene(s) if launch is None else World.from_scene(s, launch=launch)  # older trees: no launch
    if tilted:
        w.set_gravity([9.81 * math.sin(TILT), 0.0, -9.81 * math.cos(TILT)])
    return w


def arrays_bytes(obj, seen=None, depth: int = 0) -> int:
    """Bytes of every Warp array the World holds (walking its objects), for the CPU, where no
    memory pool counts them; each array once."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 6:
        return 0
    seen.add(id(obj))
    if isinstance(obj, wp.array):  # a view counts as its owner, once
        owner = owning_array(obj)
        return obj.capacity if owner is obj else arrays_bytes(owner, seen, depth)
    if isinstance(obj, dict):
        return sum(arrays_bytes(v, seen, depth + 1) for v in obj.values())
    if isinstance(obj, (list, tuple, set)):
        return sum(arrays_bytes(v, seen, depth + 1) for v in obj)
    if type(obj).__module__.startswith("impetus_ros") and hasattr(obj, "__dict__"):
        return sum(arrays_bytes(v, seen, depth + 1) for v in vars(obj).values())
    return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("label")
    ap.add_argument("sizes", nargs="+", type=int)
    ap.add_argument("--cases", nargs="+", default=["pile"], choices=CASES)
    ap.add_argument("--steps", type=int, default=2048, help="timed steps (a multiple of 64)")
    ap.add_argument("--max-registers", type=int, default=None, metavar="R",
                    help="the step kernel's register cap on CUDA (0: none; default: the engine's)")
    ap.add_argument("--ieee", action="store_true",
                    help="the step kernel with IEEE division and square root on CUDA (no fast math)")
    args = ap.parse_args()
    device = "cuda:0" if wp.is_cuda_available() else "cpu"
    launch = None
    if args.max_registers is not None or args.ieee:  # only trees that have LaunchSettings take them
        from impetus_ros.physics.stepper import LaunchSettings
        knobs = {"max_registers": args.max_registers or None} if args.max_registers is not None else {}
        launch = LaunchSettings(**knobs, **({"fast_math": False} if args.ieee else {}))
    for n in args.sizes:
        points = lattice(n, RADIUS)
        for case in args.cases:
            before = wp.get_mempool_used_mem_current(device) if device != "cpu" else 0
            w = world_for(case, points, device, launch)
            held = (wp.get_mempool_used_mem_current(device) - before) if device != "cpu" else 0
            r = run_world(w, points, device, args.steps)
            if device == "cpu":  # no pool: the arrays the world holds after its steps
                held = arrays_bytes(w)
            cap = "" if args.max_registers is None else f" max_registers={args.max_registers}"
            cap += " ieee" if args.ieee else ""
            print(f"{args.label} {case}{cap} N={len(points)} pps={r['pps']:.4e} substeps={r['substeps']} "
                  f"B/particle={held / len(points):.0f} stages={r['stages']} "
                  f"nb={r['neighbours_start']:.2f}->{r['neighbours_end']:.2f} "
                  f"low={r['lowest_centre_over_r']:.2f}", flush=True)
            del w


if __name__ == "__main__":
    main()
