"""impetus-sim: run a scene headless (no ROS) and print throughput and stats."""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time

import numpy as np

from .scene import SceneError
from .world import NonFiniteStateError, World


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="impetus-sim", description=__doc__)
    ap.add_argument("--scene", required=True, help="scene YAML file")
    ap.add_argument("--steps", type=int, default=1000, help="physics steps of world.dt")
    ap.add_argument("--device", default=None, help="override world.device (cpu, cuda, cuda:N)")
    ap.add_argument("--out", default=None, help="write the final state to this .npz file")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        world = World.from_scene(args.scene, device=args.device)
    except SceneError as exc:
        print(f"impetus-sim: {exc}", file=sys.stderr)
        return 2
    print(f"scene {args.scene}: {world.count} particles on {world.device}; stages: "
          f"{' -> '.join(world.stages)}")
    world.step(1)  # compiles (or loads) the kernels outside the timed run
    t0 = time.perf_counter()
    try:
        world.step(args.steps)
    except NonFiniteStateError as exc:
        print(f"impetus-sim: {exc}", file=sys.stderr)
        return 3
    wall = time.perf_counter() - t0
    rate = args.steps / wall if wall > 0 else float("inf")
    print(f"{args.steps} steps in {wall:.3f} s: {rate:.1f} steps/s, "
          f"{rate * world.count:.3g} particle-steps/s, real-time factor {rate * world.dt:.3f}")
    print(json.dumps(world.stats(), indent=2))
    if args.out:
        np.savez(args.out, time=world.time, **world.state())
        print(f"state written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
