"""Scene files: validate a YAML file (or dict) and turn it into plain numpy arrays.

Every error names the key path and the reason (``particles[2].block.radius: must be > 0, got -1``),
so a user never sees a traceback from deep inside the engine.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .generators import block_positions, random_positions

SOLVERS = ("dem", "impulse")
GRIDS = ("sorted", "slots")
PRECISIONS = ("float32", "float64")


class SceneError(ValueError):
    """A scene file or dict is malformed; the message starts with the offending key path."""


@dataclass
class SlotsGridConfig:
    dims: tuple[int, int, int] = (64, 64, 64)
    slots_per_cell: int = 4
    lower: tuple[float, float, float] | None = None  # None: centred on the initial particles
    cell_size: float | None = None  # None: twice the largest radius


@dataclass
class Scene:
    gravity: np.ndarray
    dt: float
    solver: str
    grid: str
    precision: str
    device: str
    seed: int
    substeps: int | None  # None: automatic (from the stable step of the stiffest contact)
    max_separation_speed: float
    slots: SlotsGridConfig
    restitution: float
    friction: float
    stiffness: float
    density: float
    position: np.ndarray  # (N, 3)
    velocity: np.ndarray
    angular_velocity: np.ndarray
    orientation: np.ndarray  # (N, 4) xyzw
    radius: np.ndarray  # (N,)
    mass: np.ndarray
    planes: np.ndarray  # (P, 4): unit normal, offset
    control_sphere: dict | None  # {"position": (3,), "velocity": (3,), "radius": float}
    particle_collisions: bool
    source: str = "<dict>"
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def count(self) -> int:
        return len(self.radius)

    def with_particles(self, position, radius, mass=None, velocity=None) -> "Scene":
        """A copy with these particles instead (arrays, for programs that build big scenes;
        mass defaults to the material density)."""
        x = np.asarray(position, dtype=np.float64).reshape(-1, 3)
        n = len(x)
        r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
        if not (np.isfinite(x).all() and np.isfinite(r).all() and (r > 0).all()):
            raise SceneError("particles: positions must be finite and radii > 0")
        m = (self.density * 4.0 / 3.0 * math.pi * r ** 3 if mass is None
             else np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,)).copy())
        v = np.zeros((n, 3)) if velocity is None else np.asarray(velocity, np.float64).reshape(n, 3)
        return replace(self, position=x, velocity=v, angular_velocity=np.zeros((n, 3)),
                       orientation=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), radius=r, mass=m)


# ---- small typed readers: each raises SceneError with the key path -----------------------------

def _fail(path: str, reason: str):
    raise SceneError(f"{path}: {reason}")


_YAML11_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def _number(v: Any, path: str, *, lo=None, hi=None, lo_open=False) -> float:
    # YAML 1.1 (PyYAML) reads 1e5 and 2.0e3 as strings: accept exactly that spelling as a number.
    if isinstance(v, str) and _YAML11_FLOAT.match(v.strip()):
        v = float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(path, f"must be a number, got {type(v).__name__} {v!r}")
    v = float(v)
    if not math.isfinite(v):
        _fail(path, f"must be finite, got {v}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        _fail(path, f"must be {'>' if lo_open else '>='} {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        _fail(path, f"must be <= {hi:g}, got {v:g}")
    return v


def _int(v: Any, path: str, *, lo=None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        _fail(path, f"must be an integer, got {type(v).__name__} {v!r}")
    if lo is not None and v < lo:
        _fail(path, f"must be >= {lo}, got {v}")
    return int(v)


def _vec(v: Any, path: str, n: int = 3) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        _fail(path, f"must be a list of {n} numbers, got {v!r}")
    return np.array([_number(x, f"{path}[{i}]") for i, x in enumerate(v)], dtype=np.float64)


def _choice(v: Any, path: str, options) -> str:
    if v not in options:
        _fail(path, f"must be one of {', '.join(options)}, got {v!r}")
    return v


def _mapping(v: Any, path: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(v, dict):
        _fail(path, f"must be a mapping, got {type(v).__name__}")
    for k in v:
        if k not in allowed:
            _fail(f"{path}.{k}" if path else str(k), f"unknown key (allowed: {', '.join(sorted(allowed))})")
    for k in required:
        if k not in v:
            _fail(f"{path}.{k}" if path else k, "required key is missing")
    return v


def _bool(v: Any, path: str) -> bool:
    if not isinstance(v, bool):
        _fail(path, f"must be true or false, got {v!r}")
    return v


def _device(v: Any, path: str) -> str:
    if not isinstance(v, str) or not (v in ("auto", "cpu", "cuda") or
                                      (v.startswith("cuda:") and v[5:].isdigit())):
        _fail(path, f"must be auto, cpu, cuda or cuda:N, got {v!r}")
    return v


# ---- the schema ---------------------------------------------------------------------------------

_TOP = {"world", "material", "particles", "planes", "control_sphere", "collisions"}
_WORLD = {"gravity", "dt", "solver", "grid", "precision", "device", "seed", "substeps",
          "max_separation_speed", "slots_grid"}
_MATERIAL = {"restitution", "friction", "stiffness", "density"}
_SPHERE = {"position", "velocity", "angular_velocity", "orientation", "radius", "mass"}
_BLOCK = {"lower", "upper", "radius", "jitter", "spacing", "velocity", "mass"}
_RANDOM = {"count", "lower", "upper", "radius", "velocity", "mass"}


def load_scene(source: str | Path | dict, **world_overrides) -> Scene:
    """Read a scene from a YAML path or a dict; ``world_overrides`` replace ``world.*`` keys."""
    if isinstance(source, dict):
        raw, name = source, "<dict>"
    else:
        name = str(source)
        try:
            text = Path(source).read_text()
        except OSError as exc:
            raise SceneError(f"{name}: cannot read scene file ({exc.strerror})") from None
        try:
            raw = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise SceneError(f"{name}: not valid YAML ({exc})") from None
        if raw is None:
            raw = {}
    try:
        return _parse(raw, name, world_overrides)
    except SceneError as exc:
        if name != "<dict>":
            raise SceneError(f"{name}: {exc}") from None
        raise


def _parse(raw: Any, name: str, overrides: dict) -> Scene:
    raw = _mapping(raw, "", _TOP, {"particles"})
    world = dict(_mapping(raw.get("world", {}), "world", _WORLD))
    world.update({k: v for k, v in overrides.items() if v is not None})
    _mapping(world, "world", _WORLD)
    mat = _mapping(raw.get("material", {}), "material", _MATERIAL)

    gravity = _vec(world.get("gravity", [0.0, 0.0, -9.81]), "world.gravity")
    dt = _number(world.get("dt", 1.0e-4), "world.dt", lo=0.0, lo_open=True)
    substeps = world.get("substeps", "auto")
    substeps = None if substeps == "auto" else _int(substeps, "world.substeps", lo=1)
    slots = _slots(world.get("slots_grid", {}))
    seed = _int(world.get("seed", 0), "world.seed", lo=0)
    density = _number(mat.get("density", 1000.0), "material.density", lo=0.0, lo_open=True)

    particles = raw["particles"]
    if not isinstance(particles, list):
        _fail("particles", f"must be a list, got {type(particles).__name__}")
    rng = np.random.default_rng(seed)
    parts = [_particle_item(item, f"particles[{i}]", density, rng) for i, item in enumerate(particles)]
    cols = ("position", "velocity", "angular_velocity", "orientation", "radius", "mass")
    shapes = {"position": (0, 3), "velocity": (0, 3), "angular_velocity": (0, 3),
              "orientation": (0, 4), "radius": (0,), "mass": (0,)}
    arrays = {c: (np.concatenate([p[c] for p in parts]) if parts else np.zeros(shapes[c]))
              for c in cols}

    planes = raw.get("planes", []) or []
    if not isinstance(planes, list):
        _fail("planes", f"must be a list, got {type(planes).__name__}")
    plane_rows = []
    for i, p in enumerate(planes):
        path = f"planes[{i}]"
        p = _mapping(p, path, {"normal", "offset"}, {"normal"})
        n = _vec(p["normal"], f"{path}.normal")
        length = float(np.linalg.norm(n))
        if length < 1e-12:
            _fail(f"{path}.normal", "must not be zero-length")
        offset = _number(p.get("offset", 0.0), f"{path}.offset")
        # Normalise n and scale the offset with it so n·x + offset = 0 is the same plane.
        plane_rows.append(np.concatenate([n / length, [offset / length]]))

    ball = None
    if raw.get("control_sphere") is not None:
        b = _mapping(raw["control_sphere"], "control_sphere", {"position", "radius", "velocity"},
                     {"position", "radius"})
        ball = {"position": _vec(b["position"], "control_sphere.position"),
                "velocity": _vec(b.get("velocity", [0, 0, 0]), "control_sphere.velocity"),
                "radius": _number(b["radius"], "control_sphere.radius", lo=0.0, lo_open=True)}

    coll = _mapping(raw.get("collisions", {}) or {}, "collisions", {"particles"})
    return Scene(
        gravity=gravity, dt=dt,
        solver=_choice(world.get("solver", "dem"), "world.solver", SOLVERS),
        grid=_choice(world.get("grid", "sorted"), "world.grid", GRIDS),
        precision=_choice(world.get("precision", "float32"), "world.precision", PRECISIONS),
        device=_device(world.get("device", "auto"), "world.device"),
        seed=seed, substeps=substeps,
        max_separation_speed=_number(world.get("max_separation_speed", 10.0),
                                     "world.max_separation_speed", lo=0.0, lo_open=True),
        slots=slots,
        restitution=_number(mat.get("restitution", 0.5), "material.restitution", lo=0.0, hi=1.0),
        friction=_number(mat.get("friction", 0.3), "material.friction", lo=0.0),
        stiffness=_number(mat.get("stiffness", 1.0e5), "material.stiffness", lo=0.0, lo_open=True),
        density=density,
        planes=np.array(plane_rows, dtype=np.float64).reshape(-1, 4),
        control_sphere=ball,
        particle_collisions=_bool(coll.get("particles", True), "collisions.particles"),
        source=name, raw=raw, **arrays,
    )


def _slots(v: Any) -> SlotsGridConfig:
    v = _mapping(v or {}, "world.slots_grid", {"dims", "slots_per_cell", "lower", "cell_size"})
    cfg = SlotsGridConfig()
    if "dims" in v:
        d = v["dims"]
        dims = [d, d, d] if isinstance(d, int) and not isinstance(d, bool) else d
        if not isinstance(dims, list) or len(dims) != 3:
            _fail("world.slots_grid.dims", f"must be an integer or a list of 3 integers, got {d!r}")
        cfg.dims = tuple(_int(x, f"world.slots_grid.dims[{i}]", lo=1) for i, x in enumerate(dims))
    if "slots_per_cell" in v:
        cfg.slots_per_cell = _int(v["slots_per_cell"], "world.slots_grid.slots_per_cell", lo=1)
    if "lower" in v:
        cfg.lower = tuple(_vec(v["lower"], "world.slots_grid.lower"))
    if "cell_size" in v:
        cfg.cell_size = _number(v["cell_size"], "world.slots_grid.cell_size", lo=0.0, lo_open=True)
    return cfg


def _mass_or_density(item: dict, path: str, radius: np.ndarray, density: float) -> np.ndarray:
    if "mass" in item:
        return np.full(len(radius), _number(item["mass"], f"{path}.mass", lo=0.0, lo_open=True))
    return density * 4.0 / 3.0 * math.pi * radius ** 3


def _particle_item(item: Any, path: str, density: float, rng) -> dict:
    if isinstance(item, dict) and "block" in item:
        _mapping(item, path, {"block"})
        return _generated(item["block"], f"{path}.block", _BLOCK, density, rng, "block")
    if isinstance(item, dict) and "random" in item:
        _mapping(item, path, {"random"})
        return _generated(item["random"], f"{path}.random", _RANDOM, density, rng, "random")
    item = _mapping(item, path, _SPHERE, {"position", "radius"})
    radius = np.array([_number(item["radius"], f"{path}.radius", lo=0.0, lo_open=True)])
    q = _vec(item.get("orientation", [0, 0, 0, 1]), f"{path}.orientation", 4)
    qn = np.linalg.norm(q)
    if qn < 1e-12:
        _fail(f"{path}.orientation", "must be a non-zero quaternion (x y z w)")
    return {
        "position": _vec(item["position"], f"{path}.position")[None],
        "velocity": _vec(item.get("velocity", [0, 0, 0]), f"{path}.velocity")[None],
        "angular_velocity": _vec(item.get("angular_velocity", [0, 0, 0]), f"{path}.angular_velocity")[None],
        "orientation": (q / qn)[None],
        "radius": radius,
        "mass": _mass_or_density(item, path, radius, density),
    }


def _generated(g: Any, path: str, allowed: set, density: float, rng, kind: str) -> dict:
    required = {"lower", "upper", "radius"} | ({"count"} if kind == "random" else set())
    g = _mapping(g, path, allowed, required)
    lower, upper = _vec(g["lower"], f"{path}.lower"), _vec(g["upper"], f"{path}.upper")
    for i in range(3):
        if upper[i] < lower[i]:
            _fail(f"{path}.upper[{i}]", f"must be >= lower[{i}] ({lower[i]:g}), got {upper[i]:g}")
    r = _number(g["radius"], f"{path}.radius", lo=0.0, lo_open=True)
    if kind == "block":
        spacing = _number(g.get("spacing", 2.0 * r), f"{path}.spacing", lo=0.0, lo_open=True)
        jitter = _number(g.get("jitter", 0.0), f"{path}.jitter", lo=0.0)
        pos = block_positions(lower, upper, r, spacing, jitter, rng)
    else:
        pos = random_positions(lower, upper, _int(g["count"], f"{path}.count", lo=0), rng)
    n = len(pos)
    radius = np.full(n, r)
    vel = _vec(g.get("velocity", [0, 0, 0]), f"{path}.velocity")
    return {
        "position": pos,
        "velocity": np.tile(vel, (n, 1)),
        "angular_velocity": np.zeros((n, 3)),
        "orientation": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        "radius": radius,
        "mass": _mass_or_density(g, path, radius, density),
    }
