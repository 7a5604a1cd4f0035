"""The ``particles:`` list of a scene file: single spheres, jittered lattice blocks and uniform
random clouds, validated into plain arrays. Every item is checked and its particles counted first;
nothing is generated unless all of them together fit the budget, and then they are generated in
order from one generator, so a seed gives the same scene.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import limits
from .budget import check_particle_budget
from .materials import Material, material_index
from .readers import fail, in_range, integer, mapping, quaternion, ranged, vector, velocity

COLUMNS = {"position": (0, 3), "velocity": (0, 3), "angular_velocity": (0, 3),  # name: empty shape
           "orientation": (0, 4), "radius": (0,), "mass": (0,), "material": (0,)}
_SPHERE = {"position", "velocity", "angular_velocity", "orientation", "radius", "mass", "material"}
_BLOCK = {"lower", "upper", "radius", "jitter", "spacing", "velocity", "mass", "material"}
_RANDOM = {"count", "lower", "upper", "radius", "velocity", "mass", "material"}


def parse_particles(items: Any, path: str, default: Material, seed: int,
                    materials: tuple[Material, ...] = ()) -> dict[str, np.ndarray]:
    """The ``particles:`` list as the columns of COLUMNS, one row a particle, in file order
    (``material``: each particle's material index, 0 the default one).

    ``default`` is the scene's material: (an item without ``material: NAME`` is of it, and its
    density gives the mass of an item without one), ``materials`` the named ones, ``seed`` the
    scene's world.seed (jitter and random clouds draw from it).
    """
    if not isinstance(items, list):
        fail(path, f"must be a list, got {type(items).__name__}")
    specs = [_particle_item(item, f"{path}[{i}]", default, materials) for i, item in enumerate(items)]
    total = sum(s.count for s in specs)
    if total > limits.MAX_PARTICLES:
        fail(path, f"{total:,} particles in all, more than {limits.MAX_PARTICLES:,}")
    for s in specs:  # name the item that alone does not fit, if one does not
        check_particle_budget(s.count, s.path)
    check_particle_budget(total, path)
    rng = np.random.default_rng(seed)
    parts = [s.build(rng) for s in specs]
    out = {c: (parts[0][c] if len(parts) == 1 else np.concatenate([p[c] for p in parts]))
           if parts else np.zeros(empty) for c, empty in COLUMNS.items()}
    out["material"] = out["material"].astype(np.int32)
    return out


def sphere_mass(density, radius):
    """The mass of a solid sphere (works on arrays of radii too)."""
    return density * 4.0 / 3.0 * math.pi * radius ** 3


@dataclass
class _Spec:
    """A validated particles[] item: how many particles it makes, and how to make them."""
    count: int
    build: Callable[[np.random.Generator], dict]  # rng -> dict of columns
    path: str  # the key a memory refusal names


def _masses(item: dict, path: str, radius: float, density: float):
    """Checks the item's mass (given, or from the density) now; returns radii -> masses."""
    if "mass" in item:
        m = ranged(item["mass"], f"{path}.mass", limits.MASS)
        return lambda r: np.full(len(r), m)
    in_range(sphere_mass(density, radius), path, limits.MASS,
             "mass (from material.density and the radius) ")
    return lambda r: sphere_mass(density, r)


def _material_of(item: dict, path: str, default: Material, materials: tuple) -> tuple[int, float]:
    """(material index, its density) of an item: its ``material: NAME``, else the default."""
    if "material" not in item:
        return 0, default.density
    k = material_index(item["material"], f"{path}.material", materials)
    return k, (default if k == 0 else materials[k - 1]).density


def _particle_item(item: Any, path: str, default: Material, materials: tuple = ()) -> _Spec:
    if isinstance(item, dict) and "block" in item:
        mapping(item, path, {"block"})
        return _generated(item["block"], f"{path}.block", _BLOCK, default, materials, "block")
    if isinstance(item, dict) and "random" in item:
        mapping(item, path, {"random"})
        return _generated(item["random"], f"{path}.random", _RANDOM, default, materials, "random")
    item = mapping(item, path, _SPHERE, {"position", "radius"})
    mat, density = _material_of(item, path, default, materials)
    position = vector(item["position"], f"{path}.position", limits.COORDINATE)
    radius = ranged(item["radius"], f"{path}.radius", limits.RADIUS)
    q = quaternion(item.get("orientation", [0, 0, 0, 1]), f"{path}.orientation")
    columns = {
        "position": position[None],
        "velocity": velocity(item.get("velocity", [0, 0, 0]), f"{path}.velocity")[None],
        "angular_velocity": velocity(item.get("angular_velocity", [0, 0, 0]), f"{path}.angular_velocity",
                                     limits.ANGULAR_SPEED, "angular speed ")[None],
        "orientation": q[None],
        "radius": np.array([radius]),
        "mass": _masses(item, path, radius, density)(np.array([radius])),
        "material": np.array([mat]),
    }
    return _Spec(1, lambda rng: columns, path)


def _generated(g: Any, path: str, allowed: set, default: Material, materials: tuple, kind: str) -> _Spec:
    required = {"lower", "upper", "radius"} | ({"count"} if kind == "random" else set())
    g = mapping(g, path, allowed, required)
    mat, density = _material_of(g, path, default, materials)
    lower = vector(g["lower"], f"{path}.lower", limits.COORDINATE)
    upper = vector(g["upper"], f"{path}.upper", limits.COORDINATE)
    for i in range(3):
        if upper[i] < lower[i]:
            fail(f"{path}.upper[{i}]", f"must be >= lower[{i}] ({lower[i]:g}), got {upper[i]:g}")
    r = ranged(g["radius"], f"{path}.radius", limits.RADIUS)
    vel = velocity(g.get("velocity", [0, 0, 0]), f"{path}.velocity")
    masses = _masses(g, path, r, density)
    if kind == "block":
        spacing = ranged(g.get("spacing", 2.0 * r), f"{path}.spacing", limits.SPACING)
        jitter = ranged(g.get("jitter", 0.0), f"{path}.jitter", limits.JITTER)
        shape = block_shape(lower, upper, r, spacing)
        count = math.prod(shape)
        if count > limits.MAX_PARTICLES:
            fail(path, f"a {' x '.join(f'{n:,}' for n in shape)} lattice: {count:.3g} particles, "
                       f"more than {limits.MAX_PARTICLES:,}")
        make = lambda rng: block_positions(lower, upper, r, spacing, jitter, rng)  # noqa: E731
    else:
        count = integer(g["count"], f"{path}.count", lo=0, hi=limits.MAX_PARTICLES)
        make = lambda rng: random_positions(lower, upper, count, rng)  # noqa: E731

    def build(rng) -> dict:
        pos = make(rng)
        n = len(pos)
        return {
            "position": pos,
            "velocity": np.tile(vel, (n, 1)),
            "angular_velocity": np.zeros((n, 3)),
            "orientation": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
            "radius": np.full(n, r),
            "mass": masses(np.full(n, r)),
            "material": np.full(n, mat),
        }
    return _Spec(count, build, path if kind == "block" else f"{path}.count")


# ---- the generators: a jittered lattice block and a uniform random cloud ----------------------



def block_shape(lower, upper, radius, spacing) -> tuple[int, int, int]:
    """Lattice points per axis of ``block_positions``, computed without allocating anything
    (callers check the product against their limits first)."""
    shape = []
    for lo, hi in zip(lower, upper):
        lo, hi = float(lo) + radius, float(hi) - radius
        shape.append(math.floor((hi - lo) / spacing + 1e-9) + 1 if hi >= lo else 0)
    return tuple(shape)


def block_positions(lower, upper, radius, spacing, jitter, rng) -> np.ndarray:
    """Lattice of centres at ``spacing`` filling [lower+r, upper-r]; ``jitter`` is a fraction of r.

    The jitter breaks the lattice's symmetry (a perfect lattice stacks like a crystal) while
    keeping neighbours from overlapping as long as jitter < (spacing - 2r)/r + 1.
    """
    lower = np.asarray(lower, float)
    axes = [lo + radius + spacing * np.arange(n)
            for lo, n in zip(lower, block_shape(lower, upper, radius, spacing))]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if jitter > 0 and len(grid):
        grid = grid + rng.uniform(-0.5, 0.5, grid.shape) * jitter * radius
    return grid


def random_positions(lower, upper, count, rng) -> np.ndarray:
    """``count`` centres uniform in the box; overlaps are allowed (the solvers cap the push)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    return lower + rng.random((count, 3)) * (upper - lower)
