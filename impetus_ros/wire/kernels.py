"""Warp kernels that write message payloads (the fixed-size rows of PointCloud2, PoseArray and
the markers' SPHERE_LIST) from the world's device arrays. Generic over the world's precision
(float32 / float64); valid on CUDA and on the CPU."""
from __future__ import annotations

from typing import Any

import warp as wp


# Rows a thread writes. On CUDA one (coalesced: neighbouring threads, neighbouring rows). On the
# CPU Warp runs threads one after another through a per-thread call; thousands of rows a thread
# save that call (1M-point cloud on this machine's CPU, interleaved medians: 5.2 -> 4.4 ms).
CPU_CHUNK = 16384


def rows_chunk(device) -> int:
    return 1 if wp.get_device(device).is_cuda else CPU_CHUNK


def eval_rows(kernel, inputs: list, rows: wp.array, device):
    """Launch a row kernel (its inputs, then chunk and rows) over ``rows``, chunk rows a thread."""
    chunk = rows_chunk(device)
    wp.launch(kernel, dim=(rows.shape[0] + chunk - 1) // chunk, device=device,
              inputs=[*inputs, chunk, rows])


@wp.func
def chunk_rows(t: int, chunk: int, n: int):
    lo = t * chunk
    return lo, wp.min(lo + chunk, n)


@wp.kernel
def cloud_rows(x: wp.array(dtype=Any), v: wp.array(dtype=Any), radius: wp.array(dtype=Any),
               with_radius: int, chunk: int, out: wp.array2d(dtype=wp.float32)):
    """One PointCloud2 point per particle: x y z speed [radius], float32; thread t writes rows
    [t * chunk, (t + 1) * chunk)."""
    lo, hi = chunk_rows(wp.tid(), chunk, out.shape[0])
    for i in range(lo, hi):
        p = x[i]
        out[i, 0] = wp.float32(p[0])
        out[i, 1] = wp.float32(p[1])
        out[i, 2] = wp.float32(p[2])
        out[i, 3] = wp.float32(wp.length(v[i]))
        if with_radius != 0:
            out[i, 4] = wp.float32(radius[i])


@wp.kernel
def pose_rows(x: wp.array(dtype=Any), q: wp.array(dtype=Any), chunk: int,
              out: wp.array2d(dtype=wp.float64)):
    """One geometry_msgs/Pose per particle: position x y z, orientation x y z w, float64; thread t
    writes rows [t * chunk, (t + 1) * chunk)."""
    lo, hi = chunk_rows(wp.tid(), chunk, out.shape[0])
    for i in range(lo, hi):
        p = x[i]
        r = q[i]
        for k in range(3):
            out[i, k] = wp.float64(p[k])
        for k in range(4):
            out[i, 3 + k] = wp.float64(r[k])


@wp.kernel
def marker_rows(x: wp.array(dtype=Any), v: wp.array(dtype=Any), stride: int, vmax: float,
                points: wp.array2d(dtype=wp.float64), colors: wp.array2d(dtype=wp.float32)):
    """Every stride-th particle as a SPHERE_LIST point and its colour: blue at rest to red at
    >= vmax (the same ramp as markers.speed_colors)."""
    j = wp.tid()
    i = j * stride
    p = x[i]
    for k in range(3):
        points[j, k] = wp.float64(p[k])
    t = wp.clamp(wp.float32(wp.length(v[i])) / vmax, 0.0, 1.0)
    colors[j, 0] = t
    colors[j, 1] = 0.3 * (1.0 - wp.abs(2.0 * t - 1.0))
    colors[j, 2] = 1.0 - t
    colors[j, 3] = 1.0
