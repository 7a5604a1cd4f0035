"""Saving and loading a world: wall time of World.save_state and World.from_state, the file's
size against the device arrays it holds, and that the loaded world steps on exactly as the saved
one (the same positions after more steps, compared bit for bit).

    python -m impetus_ros.bench.snapshot_io [--sizes 100000 1000000] [--device cuda] [--cross 20000]

The world is the throughput bench's "dem sorted" pile (floor, ball, friction), stepped 128 steps
first so the cell order, the neighbour list and the contact history are all in use. --cross N
saves an N-sphere world on the CPU, loads it on CUDA (and back) and prints how far the two copies
drift apart after 1 and 64 more steps: float32 rounding differs between the devices, so "the
same" there means within rounding, growing as a granular pile's chaos amplifies it.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.bench.throughput import RADIUS, lattice, scene
from impetus_ros.physics import World
from impetus_ros.physics.snapshot import device_arrays_nbytes


def run(n: int, device: str, folder: Path) -> dict:
    w = World.from_scene(scene(lattice(n, RADIUS), "dem", "sorted", device=device))
    w.step(128)
    wp.synchronize_device(device)
    path = folder / f"bed_{n}.npz"
    t0 = time.perf_counter()
    w.save_state(path)
    save_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    loaded = World.from_state(path, device=device)
    wp.synchronize_device(device)
    load_s = time.perf_counter() - t0
    w.step(64)
    loaded.step(64)
    same = bool(np.array_equal(w.positions(), loaded.positions()))
    held = device_arrays_nbytes(w)
    size = path.stat().st_size
    path.unlink()
    return {"n": w.count, "save_s": save_s, "load_s": load_s, "file_mb": size / 2 ** 20,
            "device_mb": held / 2 ** 20, "ratio": size / held, "same": same}


def cross(n: int, folder: Path) -> None:
    for source, target in (("cpu", "cuda:0"), ("cuda:0", "cpu")):
        w = World.from_scene(scene(lattice(n, RADIUS), "dem", "sorted", device=source))
        w.step(128)
        path = w.save_state(folder / f"cross_{n}.npz")
        other = World.from_state(path, device=target)
        drift = []
        for steps in (1, 63):
            w.step(steps)
            other.step(steps)
            drift.append(float(np.abs(w.positions() - other.positions()).max()))
        path.unlink()
        print(f"snapshot cross N={w.count} saved on {source} loaded on {target}: max |dx| after 1 step "
              f"{drift[0]:.3e} m, after 64 steps {drift[1]:.3e} m (radius {RADIUS} m)", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", type=int, default=[100_000, 1_000_000])
    ap.add_argument("--device", default="cuda:0" if wp.is_cuda_available() else "cpu")
    ap.add_argument("--cross", type=int, default=0, help="spheres for the CPU <-> CUDA check (0: none)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        for n in args.sizes:
            r = run(n, args.device, Path(d))
            print(f"snapshot N={r['n']} save={r['save_s']:.3f}s load={r['load_s']:.3f}s file={r['file_mb']:.1f}MiB "
                  f"device={r['device_mb']:.1f}MiB file/device={r['ratio']:.2f} continues_bit_for_bit={r['same']}",
                  flush=True)
        if args.cross and not wp.is_cuda_available():
            print("snapshot cross: skipped, no CUDA device here", flush=True)
        elif args.cross:
            cross(args.cross, Path(d))


if __name__ == "__main__":
    main()
