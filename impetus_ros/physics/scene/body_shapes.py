"""Rigid-body shapes built from spheres: each generator gives sphere centres and radii in the
shape's own frame, and the mass properties of the solid the spheres stand for.

The solid, not the spheres, carries the mass: a box is a solid box (analytic), a cylinder a solid
cylinder (analytic), a closed mesh its exact volume integrals (trimesh), and a cluster of spheres
the union of the spheres, sampled on a voxel grid so that overlaps count once. Mass properties
are given per unit density (volume, centre of mass, inertia about the centre of mass); the caller
multiplies by its density or mass.

Pure numpy (trimesh for meshes, imported only when one is read): no Warp, so a refused scene is
cheap. Bad input raises ShapeError naming the generator's key at fault and the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .mesh_file import MeshError, read_mesh

# Relative slack for "the sphere fits": size == 2r written in decimal must not be refused.
_FIT_TOLERANCE = 1e-9
# The same for mesh vertices, often float32 (STL): a 0.1 m edge there is 0.1 +- 1.5e-9 m.
_MESH_TOLERANCE = 1e-6
# Voxels for the union of a sphere cluster, and for the candidate lattice inside a mesh.
MAX_UNION_VOXELS = 2_000_000
MAX_UNION_WORK = 100_000_000  # voxel visits summed over the spheres (~0.3 s): bounds a hostile cluster
MAX_MESH_CANDIDATES = 4_000_000


class ShapeError(ValueError):
    """A generator refused its input: ``key`` is the generator's key at fault (``sphere_radius``,
    ``file``, ...), ``reason`` the words for the user."""

    def __init__(self, key: str, reason: str):
        super().__init__(f"{key}: {reason}")
        self.key, self.reason = key, reason


class SphereBudgetError(ShapeError):
    """More spheres than the caller's ``max_spheres``: refused before they are allocated."""


@dataclass(frozen=True)
class ShapeGeometry:
    """Spheres and unit-density mass properties, all in the generator's own frame."""
    centers: np.ndarray  # (K, 3)
    radii: np.ndarray  # (K,)
    volume: float  # m^3 (the mass at density 1)
    center_of_mass: np.ndarray  # (3,)
    inertia_per_density: np.ndarray  # (3, 3) about the centre of mass, m^5 (inertia at density 1)


# ---- box -----------------------------------------------------------------------------------------

def _axis_count(extent: float, r: float, what: str) -> int:
    if extent < 2.0 * r * (1.0 - _FIT_TOLERANCE):
        raise ShapeError("sphere_radius", f"{r:g} m is larger than the shape: {what} is {extent:g} m, "
                                          f"less than the sphere's diameter {2 * r:g} m")
    return max(1, round(extent / (2.0 * r)))


def _axis_centres(extent: float, n: int, r: float) -> np.ndarray:
    """``n`` centres inset by ``r`` from both ends of [-extent/2, extent/2], evenly spaced (one
    sphere: the middle)."""
    if n == 1:
        return np.zeros(1)
    half = 0.5 * extent - r
    return np.linspace(-half, half, n)


def _check_count(count: int, max_spheres: int | None, what: str) -> None:
    if max_spheres is not None and count > max_spheres:
        raise SphereBudgetError("sphere_radius", f"{what}: {count:.3g} spheres, more than the "
                                                 f"{max_spheres:,} the sphere budget leaves")


def box_sphere_counts(size, r: float) -> tuple[int, int, int]:
    """Spheres per axis of ``box``, computed without allocating (check the product first)."""
    return tuple(_axis_count(float(s), r, f"edge {i} ({'xyz'[i]})") for i, s in enumerate(size))


def box(size, sphere_radius: float, max_spheres: int | None = None) -> ShapeGeometry:
    """A solid box of full edge lengths ``size`` centred on the origin; spheres on a lattice of
    n_i = round(size_i / 2r) per axis whose outer spheres touch the faces."""
    a, b, c = (float(s) for s in size)
    r = float(sphere_radius)
    counts = box_sphere_counts((a, b, c), r)
    _check_count(math.prod(counts), max_spheres, f"a {' x '.join(map(str, counts))} lattice")
    axes = [_axis_centres(s, n, r) for s, n in zip((a, b, c), counts)]
    centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    volume = a * b * c
    inertia = volume / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    return ShapeGeometry(centers, np.full(len(centers), r), volume, np.zeros(3), inertia)


# ---- cylinder ------------------------------------------------------------------------------------

def _ring_layout(radius: float, r: float) -> list[tuple[float, int]]:
    """(ring radius, spheres on it) of one layer: a centre sphere, then rings out to radius - r
    spaced ~2r apart radially and ~2r along each ring."""
    reach = radius - r  # the outermost ring's centres: its spheres touch the curved wall
    rings = round(reach / (2.0 * r)) if reach > 0 else 0
    layout = [(0.0, 1)]
    for j in range(1, rings + 1):
        rho = reach * j / rings
        layout.append((rho, max(1, round(2.0 * math.pi * rho / (2.0 * r)))))
    return layout


def cylinder_sphere_count(radius: float, length: float, r: float, max_spheres: int | None = None) -> int:
    """Spheres of ``cylinder``, computed without allocating."""
    if radius < r * (1.0 - _FIT_TOLERANCE):
        raise ShapeError("sphere_radius", f"{r:g} m is larger than the shape: the radius is {radius:g} m")
    layers = _axis_count(length, r, "the length")
    rings = round(max(radius - r, 0.0) / (2.0 * r))
    # ring j holds ~pi*j spheres, a layer ~pi/2 rings^2: bound it before summing the rings
    if max_spheres is not None and layers * (1 + rings * rings) > 2 * max_spheres:
        _check_count(layers * (1 + rings * rings), max_spheres, f"{layers} layers of {rings} rings")
    return layers * sum(n for _, n in _ring_layout(radius, r))


def cylinder(radius: float, length: float, sphere_radius: float, max_spheres: int | None = None) -> ShapeGeometry:
    """A solid cylinder along z centred on the origin; layers along z as for a box, each a centre
    sphere and concentric rings, the outer spheres touching the end faces and the curved wall."""
    R, L, r = float(radius), float(length), float(sphere_radius)
    count = cylinder_sphere_count(R, L, r, max_spheres)
    _check_count(count, max_spheres, "the cylinder")
    layer = []
    for rho, n in _ring_layout(R, r):
        phi = 2.0 * math.pi * np.arange(n) / n
        layer.append(np.stack([rho * np.cos(phi), rho * np.sin(phi)], axis=-1))
    layer = np.concatenate(layer)
    zs = _axis_centres(L, _axis_count(L, r, "the length"), r)
    centers = np.concatenate([np.column_stack([layer, np.full(len(layer), z)]) for z in zs])
    volume = math.pi * R * R * L
    ixx = volume * (3.0 * R * R + L * L) / 12.0
    inertia = np.diag([ixx, ixx, volume * R * R / 2.0])
    return ShapeGeometry(centers, np.full(len(centers), r), volume, np.zeros(3), inertia)


# ---- a cluster of spheres: the union, voxel-sampled ----------------------------------------------

def sphere_union_mass_properties(centers, radii, max_voxels: int = MAX_UNION_VOXELS):
    """(volume, centre of mass, inertia per density about it) of the union of the spheres.

    Midpoint sampling on a voxel grid over the cluster's bounds: a voxel counts if its centre lies
    in any sphere. The voxel edge h is the smallest radius / 32, coarsened only as far as the
    ``max_voxels`` cap needs (a cluster wider than ~4 smallest radii each way). The error comes
    from the voxels the sphere surfaces cut, and falls with r/h; measured on a single sphere
    (volume, inertia): r/h = 32: -0.09%, -0.17%; r/h = 16: +0.6%, +1.1%; r/h = 8: +1.5%, +3%.
    The centre of mass of a symmetric cluster is exact. Cost: the voxels of each sphere's
    bounding box summed over the spheres (capped by MAX_UNION_WORK, coarsening the grid: only a
    cluster of thousands of large overlapping spheres reaches it), and one byte a voxel.
    """
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    rad = np.asarray(radii, dtype=np.float64).reshape(-1)
    lo = (c - rad[:, None]).min(axis=0)
    hi = (c + rad[:, None]).max(axis=0)
    extent = hi - lo
    h = max(rad.min() / 32.0, (float(np.prod(extent)) / max_voxels) ** (1.0 / 3.0))
    dims = np.maximum(1, np.ceil(extent / h).astype(np.int64))
    while int(np.prod(dims)) > max_voxels or _union_work(rad, h, dims) > MAX_UNION_WORK:
        h *= 1.01  # ceil may round past the cap, and many big overlapping spheres cost more: coarsen
        dims = np.maximum(1, np.ceil(extent / h).astype(np.int64))
    lo = 0.5 * (lo + hi) - 0.5 * h * dims  # centred on the bounds: a symmetric cluster stays symmetric
    axes = [lo[k] + h * (np.arange(dims[k]) + 0.5) for k in range(3)]
    occupied = np.zeros(tuple(dims), dtype=bool)
    for ck, rk in zip(c, rad):  # rasterise each sphere inside its own bounding box of voxels
        i0 = np.clip(np.floor((ck - rk - lo) / h).astype(np.int64), 0, dims)
        i1 = np.clip(np.ceil((ck + rk - lo) / h).astype(np.int64) + 1, 0, dims)
        dx, dy, dz = ((axes[k][i0[k]:i1[k]] - ck[k]) ** 2 for k in range(3))
        inside = dx[:, None, None] + dy[None, :, None] + dz[None, None, :] <= rk * rk
        occupied[i0[0]:i1[0], i0[1]:i1[1], i0[2]:i1[2]] |= inside
    cell = h ** 3
    n = occupied.sum(dtype=np.float64)
    volume = n * cell
    # moments from the grid's marginals: sums of x, x^2 and xy over occupied voxels
    plane_xy, plane_xz = occupied.sum(axis=2, dtype=np.float64), occupied.sum(axis=1, dtype=np.float64)
    plane_yz = occupied.sum(axis=0, dtype=np.float64)
    m_x, m_y, m_z = plane_xy.sum(axis=1), plane_xy.sum(axis=0), plane_xz.sum(axis=0)
    x, y, z = axes
    first = np.array([m_x @ x, m_y @ y, m_z @ z])
    com = first / n
    second = np.empty((3, 3))
    second[0, 0], second[1, 1], second[2, 2] = m_x @ x ** 2, m_y @ y ** 2, m_z @ z ** 2
    second[0, 1] = second[1, 0] = x @ plane_xy @ y
    second[0, 2] = second[2, 0] = x @ plane_xz @ z
    second[1, 2] = second[2, 1] = y @ plane_yz @ z
    # each voxel is a small cube, not a point: its own h^2/12 per axis (h^2/6 in I) is added
    covariance = second / n - np.outer(com, com) + np.eye(3) * h * h / 12.0
    inertia = volume * (np.trace(covariance) * np.eye(3) - covariance)
    return volume, com, inertia


def _union_work(radii: np.ndarray, h: float, dims: np.ndarray) -> float:
    """Voxels visited rasterising every sphere in its own bounding box."""
    side = np.minimum(np.ceil(2.0 * radii[:, None] / h) + 2.0, dims[None, :])
    return float(np.prod(side, axis=1).sum())


def spheres(centers, radii) -> ShapeGeometry:
    """Any cluster of spheres, centres in the modelling frame; the solid is their union."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    rad = np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(c),)).copy()
    volume, com, inertia = sphere_union_mass_properties(c, rad)
    return ShapeGeometry(c, rad, volume, com, inertia)


# ---- a closed mesh -------------------------------------------------------------------------------

def load_mesh(file: Path, scale: float = 1.0):
    """The closed triangle mesh in ``file`` (STL, OBJ, or any format trimesh reads) times ``scale``,
    every part wound outward as for a collider (a face or a part the file winds inward is turned),
    or ShapeError saying why not: a body needs an inside to fill with spheres and to take a mass from."""
    import trimesh  # only scenes with meshes pay for it

    try:
        m = read_mesh(file, scale)
    except MeshError as exc:
        raise ShapeError(exc.key, exc.reason) from None
    if not m.closed:
        raise ShapeError("file", f"{file} {m.why_open}: it has no inside to fill with spheres or to take a "
                                 f"mass from")
    return trimesh.Trimesh(m.vertices, m.faces, process=False)


def mesh(file: Path, sphere_radius: float, scale: float = 1.0, max_spheres: int | None = None) -> ShapeGeometry:
    """A closed mesh, its mass properties from trimesh's exact volume integrals; spheres on a
    lattice of spacing 2r over its bounds, keeping the centres inside at least r from the surface
    (the spheres then lie inside), or, if none is that deep, every centre inside. A sphere wider
    than the bounds' smallest extent is refused, as for a box."""
    from trimesh.triangles import mass_properties

    m = load_mesh(file, scale)
    props = mass_properties(m.triangles, density=1.0)  # load_mesh leaves every part a positive volume
    r = float(sphere_radius)
    lo, hi = m.bounds
    extent = hi - lo
    if extent.min() < 2.0 * r * (1.0 - _MESH_TOLERANCE):  # as for a box: no sphere fits across it
        raise ShapeError("sphere_radius", f"{r:g} m is larger than the shape: the mesh's bounds are "
                                          f"{' x '.join(f'{e:.3g}' for e in extent)} m, the smallest less "
                                          f"than the sphere's diameter {2 * r:g} m")
    n = np.maximum(1, np.ceil(extent / (2.0 * r) - _MESH_TOLERANCE)).astype(np.int64)
    candidates = math.prod(n.tolist())
    if candidates > MAX_MESH_CANDIDATES:
        raise ShapeError("sphere_radius", f"{r:g} m is too small for the mesh: a {' x '.join(map(str, n))} "
                                          f"lattice over its bounds, more than {MAX_MESH_CANDIDATES:,} points")
    middle = 0.5 * (lo + hi)
    axes = [middle[k] + 2.0 * r * (np.arange(n[k]) - 0.5 * (n[k] - 1)) for k in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = points[_lattice_inside(m, axes).reshape(-1)]
    if len(inside) == 0:
        raise ShapeError("sphere_radius", f"no centre of a lattice of spacing 2 x {r:g} m falls inside the "
                                          f"mesh: the sphere radius is too large for it")
    deep = inside[_surface_distance_at_least(m, inside, r * (1.0 - _MESH_TOLERANCE))]
    centers = deep if len(deep) else inside
    _check_count(len(centers), max_spheres, "the mesh")
    return ShapeGeometry(centers, np.full(len(centers), r), float(props.volume),
                         np.asarray(props.center_mass, dtype=np.float64),
                         np.asarray(props.inertia, dtype=np.float64))


def _lattice_inside(m, axes) -> np.ndarray:
    """(nx, ny, nz) bool: which points of the lattice ``axes`` lie inside the closed mesh ``m``.

    One ray per (x, y) column along +z instead of one per point (trimesh's ``contains``, ~0.1 ms a
    point): a point is inside where an odd number of the column's surface crossings lie below
    it. The column is shifted by 1e-7 of the mesh's size in a generic direction, so that it
    misses the mesh's edges and vertices (a lattice line often runs through a face diagonal,
    which would count twice); that moves the classification only for points that close to the
    surface, which no sphere centre at least r deep is.
    """
    xs, ys, zs = axes
    size = float((m.bounds[1] - m.bounds[0]).max())
    cx, cy = np.meshgrid(xs, ys, indexing="ij")
    origins = np.column_stack([cx.ravel() + 0.7548776662e-7 * size, cy.ravel() + 0.5698402910e-7 * size,
                               np.full(cx.size, m.bounds[0, 2] - size)])
    up = np.tile([0.0, 0.0, 1.0], (len(origins), 1))
    hits, ray, _ = m.ray.intersects_location(origins, up, multiple_hits=True)
    hits = np.asarray(hits, dtype=np.float64).reshape(-1, 3)  # no hit at all: an empty (0,) array
    ray = np.asarray(ray, dtype=np.int64).reshape(-1)
    # crossings below each lattice z: a crossing at z_h lies below z_k exactly when k >= the
    # number of lattice z not above z_h
    below = np.zeros((len(origins), len(zs) + 1), dtype=np.int64)
    np.add.at(below, (ray, np.searchsorted(zs, hits[:, 2], side="right")), 1)
    return (np.cumsum(below, axis=1)[:, :len(zs)] % 2 == 1).reshape(len(xs), len(ys), len(zs))


def _surface_distance_at_least(m, points: np.ndarray, distance: float) -> np.ndarray:
    """(N,) bool: no triangle of ``m`` is nearer than ``distance`` to the point. The triangles whose
    bounding boxes reach the point's cube of half-edge ``distance`` come from the mesh's R-tree in
    one bulk query; only those pairs are measured exactly (trimesh's own distance needs scipy)."""
    ids, counts = m.triangles_tree.intersection_v(points - distance, points + distance)
    owner = np.repeat(np.arange(len(points)), counts.astype(np.int64))
    ok = np.ones(len(points), dtype=bool)
    if len(ids):
        tri = m.triangles[ids]
        near = _point_triangle_distance(points[owner], tri[:, 0], tri[:, 1], tri[:, 2]) < distance
        ok[owner[near]] = False
    return ok


def _point_triangle_distance(p, a, b, c) -> np.ndarray:
    """Distance from each point to its triangle (rows paired), by the Voronoi regions of the
    triangle's vertices, edges and face (Ericson, Real-Time Collision Detection, 5.1.5)."""
    def dot(u, v):
        return np.einsum("ij,ij->i", u, v)

    ab, ac, ap, bp, cp = b - a, c - a, p - a, p - b, p - c
    d1, d2, d3, d4, d5, d6 = dot(ab, ap), dot(ac, ap), dot(ab, bp), dot(ac, bp), dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        closest = a + ab * (vb / denom)[:, None] + ac * (vc / denom)[:, None]  # the face
        regions = [  # later entries take precedence, as Ericson's early returns do
            (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
            (vb <= 0) & (d2 >= 0) & (d6 <= 0),
            (d6 >= 0) & (d5 <= d6),
            (vc <= 0) & (d1 >= 0) & (d3 <= 0),
            (d3 >= 0) & (d4 <= d3),
            (d1 <= 0) & (d2 <= 0),
        ]
        points = [
            b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None],
            a + ac * (d2 / (d2 - d6))[:, None],
            c,
            a + ab * (d1 / (d1 - d3))[:, None],
            b,
            a,
        ]
        for region, point in zip(regions, points):
            closest = np.where(region[:, None], point, closest)
        distance = np.linalg.norm(p - closest, axis=1)
    # a degenerate (zero-area) triangle can leave NaN: its nearest vertex bounds the distance
    vertices = np.minimum(np.minimum(np.linalg.norm(ap, axis=1), np.linalg.norm(bp, axis=1)),
                          np.linalg.norm(cp, axis=1))
    return np.fmin(distance, vertices)
