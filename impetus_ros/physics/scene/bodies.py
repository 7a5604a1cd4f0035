"""The ``bodies:`` list of a scene file: rigid bodies, each a rigid set of spheres, validated into
plain arrays.

Every item names one generator (``box``, ``cylinder``, ``spheres``, ``mesh``; see body_shapes), a
pose, velocities, a density or a mass, optionally an explicit inertia and a friction override,
and ``count`` copies placed by ``random`` or ``grid``. Errors name the key path and the reason,
as everywhere in a scene file. Every item's spheres are counted (with the scene's particles)
against the particle budget before any copy is placed, and no generator allocates past what the
budget leaves. Imports no Warp.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import limits
from . import body_shapes
from .budget import check_particle_budget
from .particles import random_positions
from .materials import Material, derived, material_index
from .readers import (fail, file_name, frozen, in_range, integer, mapping, quaternion, quote, ranged,
                      vector, velocity)


@dataclass(frozen=True, eq=False)  # eq=False: arrays inside; shapes compare (and hash) by identity
class BodyShape:
    kind: str  # "box" | "cylinder" | "spheres" | "mesh"
    params: dict  # the generator's keys, normalised (see _shape)
    sphere_offsets: np.ndarray  # (K, 3) sphere centres in the body frame, relative to the centre of mass
    sphere_radii: np.ndarray  # (K,)
    mass: float  # kg
    inertia: np.ndarray  # (3, 3) body frame, about the centre of mass (symmetric positive definite)
    shape_origin: np.ndarray  # (3,) the generator's own origin in the body frame (for drawing)


@dataclass(frozen=True, eq=False)
class Bodies:
    shapes: tuple[BodyShape, ...]  # one per body; copies of one item share one BodyShape object
    position: np.ndarray  # (B, 3) centre of mass, world frame
    orientation: np.ndarray  # (B, 4) unit quaternions x y z w
    velocity: np.ndarray  # (B, 3)
    angular_velocity: np.ndarray  # (B, 3) world frame
    material: np.ndarray  # (B,) int32 material index (scene.materials: 0 the default one)

    @property
    def count(self) -> int:
        return len(self.shapes)

    @property
    def sphere_count(self) -> int:
        return sum(len(s.sphere_radii) for s in self.shapes)


_GENERATORS = {
    "box": ({"size", "sphere_radius"}, {"size", "sphere_radius"}),
    "cylinder": ({"radius", "length", "sphere_radius"}, {"radius", "length", "sphere_radius"}),
    "spheres": ({"centers", "radii"}, {"centers", "radii"}),
    "mesh": ({"file", "sphere_radius", "scale"}, {"file", "sphere_radius"}),
}
_ITEM = set(_GENERATORS) | {"position", "orientation", "velocity", "angular_velocity", "density",
                            "mass", "inertia", "material", "count", "random", "grid"}
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass
class _Item:
    """A validated bodies[] item whose shape is built: how many copies, and how to place them."""
    shape: BodyShape
    count: int
    place: Any  # rng -> (count, 3) centres of mass
    orientation: np.ndarray | None  # (4,), or None: uniform random
    velocity: np.ndarray
    angular_velocity: np.ndarray
    material: int  # material index


def parse_bodies(items: Any, path: str, default: Material, base_dir: Path, rng: np.random.Generator,
                 particles: int, materials: list | None = None) -> Bodies | None:
    """The ``bodies:`` list as Bodies, or None when there is none (absent or empty).

    ``default`` is the scene's material: (an item's unless it names one of ``materials``, the
    named ones; an inline ``material: {friction: F}`` appends a copy with that friction to the
    list), its density an item's default. ``base_dir`` is the directory relative mesh files are
    found in, ``rng`` draws random placements and orientations, and ``particles`` is the scene's
    particle count: spheres and particles share one budget.
    """
    materials = [] if materials is None else materials
    if items is None:
        return None
    if not isinstance(items, list):
        fail(path, f"must be a list, got {type(items).__name__}")
    parsed: list[_Item] = []
    spheres = 0
    for i, item in enumerate(items):
        left = limits.MAX_PARTICLES - particles - spheres
        it = _item(item, f"{path}[{i}]", default, materials, Path(base_dir), left)
        spheres += it.count * len(it.shape.sphere_radii)
        parsed.append(it)
    if not parsed:
        return None
    check_particle_budget(particles + spheres, path)
    shapes, position, orientation, velocity, angular_velocity, material = [], [], [], [], [], []
    for it in parsed:  # in order, from one generator: a seed gives the same scene
        shapes.extend([it.shape] * it.count)
        position.append(it.place(rng))
        orientation.append(_random_quaternions(rng, it.count) if it.orientation is None
                           else np.tile(it.orientation, (it.count, 1)))
        velocity.append(np.tile(it.velocity, (it.count, 1)))
        angular_velocity.append(np.tile(it.angular_velocity, (it.count, 1)))
        material.append(np.full(it.count, it.material, dtype=np.int32))
    return Bodies(tuple(shapes), np.concatenate(position), np.concatenate(orientation),
                  np.concatenate(velocity), np.concatenate(angular_velocity), np.concatenate(material))


def _random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform on the unit 3-sphere (uniform rotations): an isotropic normal, normalised."""
    q = rng.standard_normal((n, 4))
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    while (bad := norm[:, 0] < 1e-12).any():  # measure zero, but never divide by it
        q[bad] = rng.standard_normal((int(bad.sum()), 4))
        norm = np.linalg.norm(q, axis=1, keepdims=True)
    return q / norm


def _item(item: Any, path: str, default: Material, materials: list, base_dir: Path, left: int) -> _Item:
    item = mapping(item, path, _ITEM)
    kinds = [k for k in _GENERATORS if k in item]
    if len(kinds) != 1:
        fail(path, f"needs exactly one shape ({', '.join(_GENERATORS)}), got "
                   f"{', '.join(kinds) if kinds else 'none'}")
    kind = kinds[0]
    count = integer(item.get("count", 1), f"{path}.count", lo=1, hi=limits.MAX_PARTICLES)
    place = _placement(item, path, count)
    if isinstance(item.get("orientation"), str):
        if item["orientation"] != "random":
            fail(f"{path}.orientation", f"must be a quaternion [x, y, z, w] or 'random', "
                                        f"got {quote(item['orientation'])}")
        orientation = None
    else:
        orientation = quaternion(item.get("orientation", _IDENTITY.tolist()), f"{path}.orientation")
    linear = velocity(item.get("velocity", [0, 0, 0]), f"{path}.velocity")
    angular = velocity(item.get("angular_velocity", [0, 0, 0]), f"{path}.angular_velocity",
                       limits.ANGULAR_SPEED, "angular speed ")
    if "density" in item and "mass" in item:
        fail(f"{path}.mass", "not with density: give one of them (the inertia follows from either)")
    material = _material(item.get("material"), f"{path}.material", default, materials)
    own_density = (default if material == 0 else materials[material - 1]).density
    rho = ranged(item["density"], f"{path}.density", limits.DENSITY) if "density" in item else own_density
    mass = ranged(item["mass"], f"{path}.mass", limits.MASS) if "mass" in item else None
    inertia = _inertia(item["inertia"], f"{path}.inertia") if "inertia" in item else None

    if count > left:  # every body has a sphere at least
        _over_budget(path, count, 1)
    gpath = f"{path}.{kind}"
    max_spheres = left // count
    try:
        params, geometry = _shape(kind, item[kind], gpath, base_dir, max_spheres)
    except body_shapes.ShapeError as exc:
        copies = isinstance(exc, body_shapes.SphereBudgetError) and count > 1
        fail(f"{gpath}.{exc.key}", exc.reason + (f" for each of {count:,} copies" if copies else ""))
    k = len(geometry.radii)
    if count * k > left:
        _over_budget(path, count, k)
    if mass is None:
        mass = in_range(rho * geometry.volume, path, limits.MASS, "mass (from the density and the volume) ")
    if inertia is None:
        inertia = geometry.inertia_per_density * (mass / geometry.volume)
    com = geometry.center_of_mass
    shape = BodyShape(kind, params, frozen(geometry.centers - com), frozen(geometry.radii), float(mass),
                      frozen(inertia), frozen(-com))
    return _Item(shape, count, place, orientation, linear, angular, material)


def _over_budget(path: str, count: int, spheres: int):
    fail(f"{path}.count" if count > 1 else path,
         f"{count:,} {'copies' if count > 1 else 'body'} of {'at least ' if spheres == 1 else ''}{spheres:,} "
         f"sphere{'s' if spheres > 1 else ''}: more spheres (with the particles and the bodies before) "
         f"than the {limits.MAX_PARTICLES:,} allowed")


def _shape(kind: str, g: Any, path: str, base_dir: Path, max_spheres: int):
    allowed, required = _GENERATORS[kind]
    g = mapping(g, path, allowed, required)
    if kind == "spheres":
        centers, radii = _cluster(g, path)
        if len(radii) > max_spheres:
            raise body_shapes.SphereBudgetError("centers", f"{len(radii):,} spheres, more than the "
                                                           f"{max_spheres:,} the sphere budget leaves")
        return ({"centers": centers, "radii": radii}, body_shapes.spheres(centers, radii))
    r = ranged(g["sphere_radius"], f"{path}.sphere_radius", limits.SPHERE_RADIUS)
    if kind == "box":
        size = vector(g["size"], f"{path}.size", limits.BODY_SIZE)
        return {"size": size, "sphere_radius": r}, body_shapes.box(size, r, max_spheres)
    if kind == "cylinder":
        radius = ranged(g["radius"], f"{path}.radius", limits.BODY_SIZE)
        length = ranged(g["length"], f"{path}.length", limits.BODY_SIZE)
        return ({"radius": radius, "length": length, "sphere_radius": r},
                body_shapes.cylinder(radius, length, r, max_spheres))
    file = file_name(g["file"], f"{path}.file")
    scale = ranged(g.get("scale", 1.0), f"{path}.scale", limits.MESH_SCALE)
    resolved = (base_dir / file).expanduser().absolute()
    return ({"file": str(resolved), "scale": scale, "sphere_radius": r},
            body_shapes.mesh(resolved, r, scale, max_spheres))


def _cluster(g: dict, path: str) -> tuple[np.ndarray, np.ndarray]:
    centers = g["centers"]
    if not isinstance(centers, list) or not centers:
        fail(f"{path}.centers", f"must be a non-empty list of [x, y, z], got {quote(centers)}")
    c = np.array([vector(p, f"{path}.centers[{i}]", limits.COORDINATE) for i, p in enumerate(centers)])
    radii = g["radii"]
    if isinstance(radii, numbers.Real) and not isinstance(radii, bool):
        radii = [radii] * len(c)  # one radius for all
    if not isinstance(radii, list) or len(radii) != len(c):
        fail(f"{path}.radii", f"must be one radius or a list of {len(c)} (one per centre), got {quote(radii)}")
    r = np.array([ranged(x, f"{path}.radii[{i}]", limits.SPHERE_RADIUS) for i, x in enumerate(radii)])
    return c, r


def _placement(item: dict, path: str, count: int):
    """rng -> (count, 3) centres of mass: one position, or copies by random or grid."""
    modes = [k for k in ("random", "grid") if k in item]
    if len(modes) > 1:
        fail(f"{path}.grid", "not with random: give one placement")
    if not modes:
        if "position" not in item:
            fail(f"{path}.position", "required key is missing")
        position = vector(item["position"], f"{path}.position", limits.COORDINATE)
        if count > 1:
            fail(f"{path}.count", f"{count} copies at one position would overlap: place them with "
                                  f"random: {{lower, upper}} or grid: {{lower, upper}}")
        return lambda rng: position[None].copy()
    if "position" in item:
        fail(f"{path}.position", f"not with {modes[0]} (it places the copies)")
    mode = modes[0]
    box = mapping(item[mode], f"{path}.{mode}", {"lower", "upper"}, {"lower", "upper"})
    lower = vector(box["lower"], f"{path}.{mode}.lower", limits.COORDINATE)
    upper = vector(box["upper"], f"{path}.{mode}.upper", limits.COORDINATE)
    for i in range(3):
        if upper[i] < lower[i]:
            fail(f"{path}.{mode}.upper[{i}]", f"must be >= lower[{i}] ({lower[i]:g}), got {upper[i]:g}")
    if count > 1 and not (upper > lower).any():  # every copy at one point: they would overlap
        fail(f"{path}.{mode}", f"lower == upper: a box of no extent cannot hold {count} copies")
    if mode == "random":
        return lambda rng: random_positions(lower, upper, count, rng)
    positions = grid_positions(lower, upper, count)
    return lambda rng: positions.copy()


def grid_positions(lower, upper, count: int) -> np.ndarray:
    """``count`` points on a lattice spanning [lower, upper] (corners included; one point on an
    axis: its middle), as many per axis as the count needs, in the box's proportions; filled in
    order with the last axis fastest, as particle blocks are."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    extent = upper - lower
    n = np.ones(3, dtype=np.int64)
    spans = extent > 0
    if count > 1 and spans.any():
        cell = (float(np.prod(extent[spans])) / count) ** (1.0 / int(spans.sum()))
        n[spans] = np.maximum(1, np.floor(extent[spans] / cell)).astype(np.int64)
        while math.prod(n.tolist()) < count:  # add a layer across the widest gaps: a few steps
            gaps = np.where(spans, extent / n, -1.0)
            n[int(np.argmax(gaps))] += 1
    axes = [np.linspace(lo, hi, k) if k > 1 else np.array([0.5 * (lo + hi)])
            for lo, hi, k in zip(lower, upper, n)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)[:count]


def _inertia(v: Any, path: str) -> np.ndarray:
    """3 principal moments, or a 3x3 symmetric positive-definite matrix, that a solid can have."""
    if isinstance(v, list) and len(v) == 3 and all(isinstance(row, list) for row in v):
        m = np.array([vector(row, f"{path}[{i}]") for i, row in enumerate(v)])
        scale = float(np.abs(m).max())
        if not np.allclose(m, m.T, rtol=0.0, atol=1e-9 * scale):
            fail(path, f"must be symmetric, got {quote(v)}")
        m = 0.5 * (m + m.T)
        try:
            principal = np.linalg.eigvalsh(m)
        except np.linalg.LinAlgError:
            fail(path, f"has no eigenvalues, got {quote(v)}")
        if principal.min() <= 0.0:
            fail(path, f"must be positive definite: principal moments {_moments(principal)}")
        for p in principal:
            in_range(float(p), path, limits.INERTIA, "principal moment ")
    elif isinstance(v, list) and len(v) == 3:
        principal = vector(v, path, limits.INERTIA)
        m = np.diag(principal)
    else:
        fail(path, f"must be 3 principal moments [ixx, iyy, izz] or a 3x3 symmetric matrix, got {quote(v)}")
    a, b, c = np.sort(principal)
    if a + b < c * (1.0 - 1e-9):
        fail(path, f"principal moments {_moments(principal)} break the triangle inequality "
                   f"(the two smaller must sum to at least the largest): no solid has them")
    return m


def _moments(p) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in p) + "]"


def _material(mat: Any, path: str, default: Material, materials: list) -> int:
    """A body's ``material:``: a name, or an inline {friction: F} (the default material with that
    friction)."""
    if mat is None:
        return 0
    if isinstance(mat, str):
        return material_index(mat, path, tuple(materials))
    if isinstance(mat, dict) and "restitution" in mat:
        fail(f"{path}.restitution", "not an inline setting of a body: name a material of "
                                    "materials: with its restitution (or give the pair's in material_pairs)")
    mat = mapping(mat, path, {"friction"})
    if "friction" not in mat:
        return 0
    friction = ranged(mat["friction"], f"{path}.friction", limits.FRICTION)
    return derived(materials, 0, friction, default, path)
