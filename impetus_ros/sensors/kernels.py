"""Sensor kernels: one ray per pixel (depth camera) or per cell (height map), against everything the
world holds. The spheres (grains and bodies' spheres), solids and meshes are intersected with the
movie renderer's functions (render/kernels.py); planes are solid below n·x + offset = 0 and are met
from their free side. Valid on the CPU and on CUDA.
"""
from __future__ import annotations

from typing import Any

import warp as wp

from impetus_ros.render.kernels import (INF, Meshes, Occupancy, Solids, height_over, march_spheres,
                                        trace_meshes, trace_solids)


@wp.struct
class Spheres:
    """Every sphere the world holds, float32, in the world's storage order (order does not matter to
    a ray), with the HashGrid and occupancy grid a ray marches through."""
    grid: wp.uint64
    centres: wp.array(dtype=wp.vec3)
    radii: wp.array(dtype=float)
    count: int
    reach: float  # the largest radius
    step: float   # the HashGrid's cell
    occ: Occupancy


@wp.kernel
def gather_spheres(x: wp.array(dtype=Any), radius: wp.array(dtype=Any), count: int, threads: int,
                   centres: wp.array(dtype=wp.vec3), radii: wp.array(dtype=float),
                   bounds: wp.array(dtype=float)):
    """float32 copies (the world may be float64) and their box: bounds = -min xyz, max xyz, taken
    as six maxima so one atomic op serves both. Thread t takes spheres t, t + threads, ... (reads
    stay coalesced) and adds its own box once: a million spheres make a few hundred thousand
    atomic operations on six addresses, not six million. A non-finite sphere is shrunk to nothing
    at the origin (the world faults on one; a sensor must not take the grid down with it)."""
    t = wp.tid()
    lo = wp.vec3(3.0e38)
    hi = wp.vec3(-3.0e38)
    for i in range(t, count, threads):
        c = wp.vec3(float(x[i][0]), float(x[i][1]), float(x[i][2]))
        r = float(radius[i])
        if not (wp.isfinite(c) and wp.isfinite(r)):
            c = wp.vec3(0.0)
            r = 0.0
        centres[i] = c
        radii[i] = r
        lo = wp.min(lo, c - wp.vec3(r))
        hi = wp.max(hi, c + wp.vec3(r))
    for k in range(3):
        wp.atomic_max(bounds, k, -lo[k])
        wp.atomic_max(bounds, 3 + k, hi[k])


@wp.func
def first_hit(spheres: Spheres, solids: Solids, meshes: Meshes, planes: wp.array(dtype=wp.vec4),
              o: wp.vec3, d: wp.vec3, t_max: float) -> float:
    """Distance along the unit ray to the first surface it enters within (0, t_max); INF if none."""
    t = t_max
    if spheres.count > 0:
        h = march_spheres(spheres.grid, spheres.centres, spheres.radii, spheres.reach, spheres.step,
                          spheres.occ, o, d, 0.0, t, 0)
        if h.index >= 0:
            t = h.t
    if solids.kinds.shape[0] > 0:
        sh = trace_solids(solids, o, d, 0.0, t, 0)
        if sh.index >= 0:
            t = sh.t
    if meshes.ids.shape[0] > 0:
        mh = trace_meshes(meshes, o, d, 0.0, t, 0)
        if mh.index >= 0:
            t = mh.t
    for i in range(planes.shape[0]):
        pl = planes[i]
        denom = pl[0] * d[0] + pl[1] * d[1] + pl[2] * d[2]
        if denom < 0.0:  # met from above its surface
            tp = -height_over(pl, o) / denom
            if tp > 0.0 and tp < t:
                t = tp
    if t >= t_max:
        return INF
    return t


@wp.kernel
def depth_pixels(spheres: Spheres, solids: Solids, meshes: Meshes, planes: wp.array(dtype=wp.vec4),
                 eye: wp.vec3, optical: wp.mat33, focal: float, cx: float, cy: float,
                 near: float, far: float, depth: wp.array2d(dtype=float)):
    """depth[v, u]: the distance along the optical axis (z) to the first surface the pixel's ray
    meets, NaN where that is nearer than `near`, farther than `far`, or nothing. `optical`'s columns
    are the optical frame's x (right), y (down), z (forward) in the world."""
    v, u = wp.tid()
    ray = wp.vec3((float(u) - cx) / focal, (float(v) - cy) / focal, 1.0)
    length = wp.length(ray)  # the ray's length per metre of depth
    d = optical @ (ray / length)
    t = first_hit(spheres, solids, meshes, planes, eye, d, far * length * 1.0001)
    z = t / length
    if t >= INF or z < near or z > far:
        depth[v, u] = wp.nan
    else:
        depth[v, u] = z


@wp.kernel
def depth_points(depth: wp.array2d(dtype=float), focal: float, cx: float, cy: float,
                 points: wp.array2d(dtype=wp.vec3)):
    """points[v, u]: pixel (u, v)'s point in the optical frame, z its depth, NaN where it has none
    (K's inverse: x = (u - cx) z / f, y = (v - cy) z / f)."""
    v, u = wp.tid()
    z = depth[v, u]
    points[v, u] = wp.vec3((float(u) - cx) * z / focal, (float(v) - cy) * z / focal, z)


@wp.kernel
def height_cells(spheres: Spheres, solids: Solids, meshes: Meshes, planes: wp.array(dtype=wp.vec4),
                 x0: float, y0: float, resolution: float, top: float, floor: float,
                 height: wp.array2d(dtype=float)):
    """height[row, col]: z of the highest surface on the vertical line through the cell's centre
    (row along y, col along x, both from the lower corner), `floor` where there is none. The ray
    comes down from `top`, above every sphere and collider; a plane counts where it has a top (a
    floor or a slope, normal z > 0: its height is exact, wherever `top` is), walls do not."""
    row, col = wp.tid()
    o = wp.vec3(x0 + (float(col) + 0.5) * resolution, y0 + (float(row) + 0.5) * resolution, top)
    t = first_hit(spheres, solids, meshes, planes, o, wp.vec3(0.0, 0.0, -1.0), INF)
    found = t < INF
    z = top - t
    for i in range(planes.shape[0]):
        pl = planes[i]
        if pl[2] > 1.0e-6:
            zp = -(pl[0] * o[0] + pl[1] * o[1] + pl[3]) / pl[2]
            if not found or zp > z:
                z = zp
                found = True
    if found:
        height[row, col] = z
    else:
        height[row, col] = floor
