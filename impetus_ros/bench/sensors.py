"""Sensor cost: a 640x480 depth image and a height map of a resting bed, on the world's device,
against the bare physics step of the same world.

    python -m impetus_ros.bench.sensors [--sizes 100000 1000000] [--device cuda:0]

The bed is the throughput bench's lattice (floor, friction), stepped 64 steps first. A camera 45°
down from above one corner sees the whole top; the height map covers it at one radius a cell.
"geometry" is the per-state part (spheres to float32, their box, the HashGrid, the occupancy
grid), paid once per state whichever sensors render it; "depth" and "height" are one render
each after it, read back to the host as World.render_depth and World.height_map return them;
"on device" the same depth render left on the device, as the node renders it before encoding the
message there; "frame" the two together with the geometry (what a state with both sensors due
costs). Each figure is the median of --repeats, synchronised.
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
import warp as wp

from impetus_ros.bench.throughput import RADIUS, lattice, scene
from impetus_ros.physics import World, quaternions
from impetus_ros.physics.scene.sensors import depth_camera_spec
from impetus_ros.sensors.depth_camera import DepthCamera


def timed(fn, device, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        wp.synchronize_device(device)
        t0 = time.perf_counter()
        fn()
        wp.synchronize_device(device)
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def run(n: int, device: str, repeats: int) -> dict:
    w = World.from_scene(scene(lattice(n, RADIUS), "dem", "sorted", device=device))
    w.step(64)
    x = w.positions()
    lo, hi = x.min(0), x.max(0)
    target = (lo + hi) / 2
    eye = np.array([lo[0], lo[1], hi[2] + (hi[0] - lo[0])])
    fwd = (target - eye) / np.linalg.norm(target - eye)
    left = np.cross([0, 0, 1.0], fwd)
    left /= np.linalg.norm(left)
    q = quaternions.from_matrix(np.column_stack([fwd, left, np.cross(fwd, left)]))
    cam = dict(width=640, height=480, horizontal_fov=math.radians(70.0), far=100.0)
    grid = dict(lower=lo[:2], upper=hi[:2], resolution=RADIUS * 2)
    geometry = w.sensors.geometry
    w.render_depth(eye, q, **cam)  # compile and allocate
    w.height_map(**grid)

    def rebuild():
        geometry.invalidate()
        geometry.current()
    t_geom = timed(rebuild, device, repeats)
    t_depth = timed(lambda: w.render_depth(eye, q, **cam), device, repeats)
    camera = DepthCamera(depth_camera_spec(cam, "bench"), w.device)
    t_device = timed(lambda: camera.render(geometry, eye, q), device, repeats)
    t_height = timed(lambda: w.height_map(**grid), device, repeats)

    def frame():
        geometry.invalidate()
        w.render_depth(eye, q, **cam)
        w.height_map(**grid)
    t_frame = timed(frame, device, repeats)
    t_step = timed(lambda: w.step(64), device, 3) / 64
    depth = w.render_depth(eye, q, **cam)
    cells = int(np.prod(w.height_map(**grid).shape))
    return {"n": w.count, "geometry_ms": 1e3 * t_geom, "depth_ms": 1e3 * t_depth,
            "depth_device_ms": 1e3 * t_device, "height_ms": 1e3 * t_height,
            "frame_ms": 1e3 * t_frame, "step_ms": 1e3 * t_step, "hit": float(np.isfinite(depth).mean()),
            "cells": cells}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", type=int, default=[100_000, 1_000_000])
    ap.add_argument("--device", default="cuda:0" if wp.is_cuda_available() else "cpu")
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args(argv)
    name = wp.get_device(args.device).name
    for n in args.sizes:
        r = run(n, args.device, args.repeats)
        print(f"sensors N={r['n']} on {name}: geometry {r['geometry_ms']:.3f} ms, depth 640x480 "
              f"{r['depth_ms']:.3f} ms (on device {r['depth_device_ms']:.3f} ms, hit {100 * r['hit']:.0f}%), "
              f"height map {r['cells']} cells "
              f"{r['height_ms']:.3f} ms, both with geometry {r['frame_ms']:.3f} ms; physics step "
              f"{r['step_ms']:.3f} ms", flush=True)


if __name__ == "__main__":
    main()
