"""Collider shapes: the kind table, each shape's signed distance on the device, and the host-side
sizes the kernel reads. A new shape is a row of COLLIDER_KINDS, an ``sdf_*`` function, its branch
in ``make_collider_distance`` and its case in ``bound_and_size`` (and its parser).

Every ``sdf_*`` takes the query point in the collider's frame and returns (signed distance from
the surface, < 0 inside; outward unit normal there), in the precision of the point.
``world_extent`` gives the world-axis box that holds a posed shape: the step's first, cheap test
(a long floor's bounding sphere holds a whole bed; its box only the grains that touch it).
"""

import functools
import math
from typing import Any

import numpy as np
import warp as wp

from ..kernel_args import scalar_type

COLLIDER_KINDS = ("sphere", "box", "capsule", "cylinder", "mesh")
SPHERE_KIND, BOX_KIND, CAPSULE_KIND, CYLINDER_KIND, MESH_KIND = (wp.constant(i) for i in range(5))


@wp.func
def sdf_capsule(p: Any, size: Any):
    """A capsule along z (size: radius, half length); a sphere is one with no length."""
    zero = type(p[0])(0.0)
    c = type(p)(zero, zero, wp.clamp(p[2], -size[1], size[1]))
    dv = p - c
    dl = wp.length(dv)
    nl = type(p)(zero, zero, type(p[0])(1.0))
    if dl > type(p[0])(1.0e-12):
        nl = dv / dl
    return dl - size[0], nl


@wp.func
def sdf_box(p: Any, size: Any):
    """A box of half edges ``size``; inside, out through the nearest face."""
    zero = type(p[0])(0.0)
    one = type(p[0])(1.0)
    q = type(p)(wp.abs(p[0]) - size[0], wp.abs(p[1]) - size[1], wp.abs(p[2]) - size[2])
    out = type(p)(wp.max(q[0], zero), wp.max(q[1], zero), wp.max(q[2], zero))
    lo = wp.length(out)
    d = lo
    nl = type(p)(zero, zero, zero)
    if lo > zero:
        nl = type(p)(wp.sign(p[0]) * out[0], wp.sign(p[1]) * out[1], wp.sign(p[2]) * out[2]) / lo
    else:
        a = int(0)
        if q[1] > q[a]:
            a = 1
        if q[2] > q[a]:
            a = 2
        d = q[a]
        nl[a] = one
        if p[a] < zero:
            nl[a] = -one
    return d, nl


@wp.func
def sdf_cylinder(p: Any, size: Any):
    """A cylinder along z (size: radius, half length) with flat caps and a sharp rim."""
    zero = type(p[0])(0.0)
    one = type(p[0])(1.0)
    rho = wp.sqrt(p[0] * p[0] + p[1] * p[1])
    u = type(p)(one, zero, zero)
    if rho > type(p[0])(1.0e-12):
        u = type(p)(p[0] / rho, p[1] / rho, zero)
    dr = rho - size[0]
    dz = wp.abs(p[2]) - size[1]
    axial = type(p)(zero, zero, wp.sign(p[2]))
    d = dz
    nl = axial
    if dr > zero and dz > zero:  # beyond the rim
        d = wp.sqrt(dr * dr + dz * dz)
        nl = (u * dr + axial * dz) / d
    elif dr > dz:
        d = dr
        nl = u
    return d, nl


@wp.func
def sdf_mesh(p: Any, mesh: wp.uint64, closed: int, reach: Any, tol: Any):
    """A triangle mesh (Warp's BVH, float32). A closed mesh has an inside and pushes out through
    the nearest face; an open one is a two-sided surface. Farther than ``reach``: no surface
    (distance 1e30)."""
    d = type(p[0])(1.0e30)
    nl = type(p)(type(p[0])(0.0), type(p[0])(0.0), type(p[0])(1.0))
    pf = wp.vec3(float(p[0]), float(p[1]), float(p[2]))
    if closed != 0:
        hit = wp.mesh_query_point_sign_normal(mesh, pf, float(reach))
    else:
        hit = wp.mesh_query_point_no_sign(mesh, pf, float(reach))
    if hit.result:
        cp = wp.mesh_eval_position(mesh, hit.face, hit.u, hit.v)
        dv = pf - cp
        dl = wp.length(dv)
        fn = wp.mesh_eval_face_normal(mesh, hit.face)
        # Within tol of the surface p - cp is round-off, not a direction: take the face's normal.
        near = dl < float(tol)
        nf = fn
        if closed != 0:
            d = type(p[0])(dl * hit.sign)
            if not near:
                nf = dv * (hit.sign / dl)
        else:
            d = type(p[0])(dl)
            if not near:
                nf = dv / dl
            elif wp.dot(fn, dv) < 0.0:
                nf = -fn
        nl = type(p)(type(p[0])(nf[0]), type(p[0])(nf[1]), type(p[0])(nf[2]))
    return d, nl


@wp.func
def world_extent(kind: int, size: Any, bound: Any, q: Any):
    """Half edges of the world-axis box about the collider's origin that holds the whole shape
    posed by ``q`` (a mesh: its bounding sphere's box); slightly grown for round-off."""
    zero = type(bound)(0.0)
    one = type(bound)(1.0)
    e = type(size)(bound, bound, bound)
    if kind == BOX_KIND:
        ex = wp.quat_rotate(q, type(size)(one, zero, zero))
        ey = wp.quat_rotate(q, type(size)(zero, one, zero))
        ez = wp.quat_rotate(q, type(size)(zero, zero, one))
        for k in range(3):
            e[k] = wp.abs(ex[k]) * size[0] + wp.abs(ey[k]) * size[1] + wp.abs(ez[k]) * size[2]
    elif kind != MESH_KIND:  # sphere, capsule, cylinder: about the local z axis
        a = wp.quat_rotate(q, type(size)(zero, zero, one))
        for k in range(3):
            across = one  # a sphere's or a capsule's caps reach r every way
            if kind == CYLINDER_KIND:  # a flat cap, a disc of radius r across the axis
                across = wp.sqrt(wp.max(one - a[k] * a[k], zero))
            e[k] = size[1] * wp.abs(a[k]) + size[0] * across
    grow = type(bound)(1.0e-5) * bound
    for k in range(3):
        e[k] = wp.min(e[k], bound) + grow
    return e


@functools.lru_cache(maxsize=None)
def make_collider_distance(precision: str, kinds: tuple):
    """collider_distance(kind, p, size, mesh, closed, reach, tol) -> (d, normal) over the kinds a
    scene has (the others are compiled out)."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    C_SPHERE, C_BOX, C_CAPSULE, C_CYLINDER, C_MESH = (k in kinds for k in COLLIDER_KINDS)

    @wp.func
    def collider_distance(kind: int, p: vec3, size: vec3, mesh: wp.uint64, closed: int,
                          reach: scalar, tol: scalar):
        d = scalar(1.0e30)
        nl = vec3(scalar(0.0), scalar(0.0), scalar(1.0))
        if wp.static(C_SPHERE or C_CAPSULE):
            if kind == SPHERE_KIND or kind == CAPSULE_KIND:
                d, nl = sdf_capsule(p, size)
        if wp.static(C_BOX):
            if kind == BOX_KIND:
                d, nl = sdf_box(p, size)
        if wp.static(C_CYLINDER):
            if kind == CYLINDER_KIND:
                d, nl = sdf_cylinder(p, size)
        if wp.static(C_MESH):
            if kind == MESH_KIND:
                d, nl = sdf_mesh(p, mesh, closed, reach, tol)
        return d, nl

    return collider_distance


def bound_and_size(spec) -> tuple[float, np.ndarray]:
    """(bounding-sphere radius about the origin, the kernel's size vector) of a shape."""
    p = spec.params
    if spec.kind == "sphere":
        return float(p["radius"]), np.array([p["radius"], 0.0, 0.0])
    if spec.kind == "box":
        half = 0.5 * np.asarray(p["size"], dtype=np.float64)
        return float(np.linalg.norm(half)), half
    if spec.kind in ("capsule", "cylinder"):
        r, hl = float(p["radius"]), 0.5 * float(p["length"])
        bound = hl + r if spec.kind == "capsule" else math.hypot(r, hl)
        return bound, np.array([r, hl, 0.0])
    return float(np.linalg.norm(spec.vertices, axis=1).max()), np.zeros(3)  # mesh
