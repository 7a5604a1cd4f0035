"""Scene files: validate a YAML file (or dict) and turn it into plain numpy arrays.

Every error names the key path and the reason (``particles[2].block.radius: must be >= 1e-05 m,
got -1``), so a user never sees a traceback from deep inside the engine. Every number is checked
against its rule in ``limits`` (the same rule World's setters and the node's parameters use), and
a hostile file costs bounded time and memory: it is read up to a size limit, its YAML nodes are
counted as they are read (an alias counts every node it repeats), and the particle count and its
memory are checked before anything is allocated. Imports no Warp: a refused scene is cheap.
"""
from __future__ import annotations

import math
import numbers
import os
import reprlib
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import limits
from .generators import block_positions, block_shape, random_positions
from .scene_file import SceneError, clip as _clip, load_yaml, read_text

if TYPE_CHECKING:
    from .scene_bodies import Bodies

SOLVERS = ("dem", "impulse")
GRIDS = ("sorted", "slots")
PRECISIONS = ("float32", "float64")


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
    bodies: Bodies | None = None  # rigid bodies (scene_bodies); None: the scene has none
    colliders: tuple = ()  # ColliderSpecs (scene_colliders), in file order

    @property
    def count(self) -> int:
        return len(self.radius)

    def with_particles(self, position, radius, mass=None, velocity=None) -> "Scene":
        """A copy with these particles instead (arrays, for programs that build big scenes;
        mass defaults to the material density). The scene file's rules apply to every particle."""
        x = np.asarray(position, dtype=np.float64).reshape(-1, 3)
        n = len(x)
        _check_particle_budget(n, "particles")
        r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
        _check_column(x, limits.COORDINATE, lambda i, k: f"particles[{i}].position[{k}]")
        _check_column(r, limits.RADIUS, lambda i, k: f"particles[{i}].radius")
        if mass is None:
            m = _sphere_mass(self.density, r)
            _check_column(m, limits.MASS, lambda i, k: f"particles[{i}]",
                          "mass (from material.density and the radius) ")
        else:
            m = np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,)).copy()
            _check_column(m, limits.MASS, lambda i, k: f"particles[{i}].mass")
        v = np.zeros((n, 3)) if velocity is None else np.asarray(velocity, np.float64).reshape(n, 3)
        _check_column(v, _FINITE, lambda i, k: f"particles[{i}].velocity[{k}]")
        speed = np.hypot(np.hypot(v[:, 0], v[:, 1]), v[:, 2])  # hypot: no overflow for 1e300
        _check_column(speed, limits.SPEED, lambda i, k: f"particles[{i}].velocity", "speed ")
        return replace(self, position=x, velocity=v, angular_velocity=np.zeros((n, 3)),
                       orientation=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), radius=r, mass=m)


def load_scene(source: str | Path | dict, **world_overrides) -> Scene:
    """Read a scene from a YAML path or a dict; ``world_overrides`` replace ``world.*`` keys."""
    if isinstance(source, dict):
        raw, name, base_dir = source, "<dict>", Path.cwd()
    else:
        name, base_dir = str(source), Path(source).absolute().parent  # mesh files are found here
        try:
            raw = load_yaml(read_text(Path(source)))
        except SceneError as exc:
            raise SceneError(f"{name}: {exc}") from None
    try:
        return _parse(raw, name, world_overrides, base_dir)
    except SceneError as exc:
        if name != "<dict>":
            raise SceneError(f"{name}: {exc}") from None
        raise


# ---- small typed readers: each raises SceneError with the key path and a short quote -----------

_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 40, 40, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4
_REPR.maxlevel = 3


def _quote(v: Any) -> str:
    """A short repr of a bad value: a value built from aliases can expand to gigabytes."""
    try:
        return _clip(_REPR.repr(v), 60)
    except Exception:  # a repr that fails (an int past Python's digit limit): name the type only
        return f"<{type(v).__name__}>"


def _key(k: Any) -> str:
    return k if isinstance(k, str) and k.isprintable() and len(k) <= 40 else _quote(k)


def _fail(path: str, reason: str):
    raise SceneError(f"{path}: {reason}")


def _number(v: Any, path: str) -> float:
    """A finite float; strings are refused, whatever they look like (see _Resolver)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        _fail(path, f"must be a number, got {type(v).__name__} {_quote(v)}")
    try:
        f = float(v)
    except OverflowError:
        _fail(path, "must be finite, got a number too large for a float")
    if not math.isfinite(f):
        _fail(path, f"must be finite, got {f}")
    return f


def _ranged(v: Any, path: str, rule: limits.Range) -> float:
    return _in_range(_number(v, path), path, rule)


def _in_range(v: float, path: str, rule: limits.Range, what: str = "") -> float:
    """``v`` checked by ``rule``, in its words (check() says "<name> must be ...")."""
    try:
        return rule.check(v, path)
    except ValueError as exc:
        _fail(path, what + str(exc)[len(path) + 1:])


def _int(v: Any, path: str, *, lo: int = 0, hi: int | None = None, what: str = "an integer") -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        _fail(path, f"must be {what}, got {type(v).__name__} {_quote(v)}")
    if v < lo:
        _fail(path, f"must be >= {lo}, got {_quote(v)}")
    if hi is not None and v > hi:
        _fail(path, f"must be <= {hi}, got {_quote(v)}")
    return int(v)


def _list(v: Any, path: str, n: int) -> list:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        _fail(path, f"must be a list of {n} numbers, got {_quote(v)}")
    return v


def _vec(v: Any, path: str, rule: limits.Range | None = None, n: int = 3) -> np.ndarray:
    """``n`` finite numbers, each checked by ``rule`` if given."""
    items = _list(v, path, n)
    check = (lambda x, p: _ranged(x, p, rule)) if rule else _number
    return np.array([check(x, f"{path}[{i}]") for i, x in enumerate(items)], dtype=np.float64)


def _velocity(v: Any, path: str, rule: limits.Range = limits.SPEED, what: str = "speed ") -> np.ndarray:
    """A vector of finite components whose length (the speed) ``rule`` accepts."""
    vec = _vec(v, path)
    speed = min(math.hypot(*vec), sys.float_info.max)  # hypot scales: no overflow for 1e300
    _in_range(speed, path, rule, what)
    return vec


def _direction(v: Any, path: str, n: int, zero: str) -> tuple[np.ndarray, float]:
    """A unit vector and the length it had; scaled first, so 1e300 or 1e-300 components work."""
    vec = _vec(v, path, n=n)
    scale = float(np.abs(vec).max())
    if scale == 0.0:
        _fail(path, zero)
    unit = vec / scale
    norm = float(np.linalg.norm(unit))
    return unit / norm, scale * norm


def _choice(v: Any, path: str, options) -> str:
    if not isinstance(v, str) or v not in options:
        _fail(path, f"must be one of {', '.join(options)}, got {_quote(v)}")
    return v


def _mapping(v: Any, path: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(v, dict):
        _fail(path, f"must be a mapping, got {type(v).__name__}")
    for k in v:
        if k not in allowed:
            _fail(f"{path}.{_key(k)}" if path else _key(k),
                  f"unknown key (allowed: {', '.join(sorted(allowed))})")
    for k in sorted(required):
        if k not in v:
            _fail(f"{path}.{k}" if path else k, "required key is missing")
    return v


def _bool(v: Any, path: str) -> bool:
    if not isinstance(v, bool):
        _fail(path, f"must be true or false, got {_quote(v)}")
    return v




def _device(v: Any, path: str) -> str:
    if not isinstance(v, str) or not limits.DEVICE_NAME.fullmatch(v):
        _fail(path, f"must be auto, cpu, cuda or cuda:N, got {_quote(v)}")
    return v


def _sphere_mass(density, radius):
    return density * 4.0 / 3.0 * math.pi * radius ** 3


_FINITE = limits.Range(-math.inf, math.inf)


def _check_column(values: np.ndarray, rule: limits.Range, path, what: str = "") -> None:
    """Vectorised ``rule`` over an (N,) or (N, k) array; the first bad entry is reported as
    ``path(i, k)`` would name it in a scene file."""
    with np.errstate(invalid="ignore"):
        low = values <= rule.lo if rule.lo_open else values < rule.lo
        bad = ~np.isfinite(values) | low | (values > rule.hi)
    if bad.any():
        i, *k = np.unravel_index(int(np.flatnonzero(bad)[0]), values.shape)
        name = path(int(i), int(k[0]) if k else 0)
        _in_range(float(values[(i, *k)]), name, rule, what)


# ---- particle count and memory, before anything is allocated -----------------------------------

def _memory_available() -> int | None:
    """Bytes this process can still allocate: free memory, and its address-space limit."""
    avail = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            pass
    try:  # an address-space limit (ulimit -v) bounds this process below what the machine has
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/statm") as f:
                used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            left = soft - used - limits.RUNTIME_ADDRESS_SPACE
            avail = left if avail is None else min(avail, left)
    except (ImportError, OSError, ValueError):
        pass
    return avail


def _check_particle_budget(count: int, path: str) -> None:
    if count > limits.MAX_PARTICLES:
        _fail(path, f"{count:,} particles, more than {limits.MAX_PARTICLES:,}")
    need = count * (limits.BYTES_PER_PARTICLE + limits.HOST_BYTES_PER_PARTICLE)
    avail = _memory_available()
    if avail is not None and need > avail:
        _fail(path, f"{count:,} particles need {need / 2 ** 30:.2f} GiB, more than the "
                    f"{max(avail, 0) / 2 ** 30:.2f} GiB of memory available")


# ---- the schema ---------------------------------------------------------------------------------

_TOP = {"world", "material", "particles", "bodies", "planes", "control_sphere", "collisions", "colliders"}
_WORLD = {"gravity", "dt", "solver", "grid", "precision", "device", "seed", "substeps",
          "max_separation_speed", "slots_grid"}
_MATERIAL = {"restitution", "friction", "stiffness", "density"}
_SPHERE = {"position", "velocity", "angular_velocity", "orientation", "radius", "mass"}
_BLOCK = {"lower", "upper", "radius", "jitter", "spacing", "velocity", "mass"}
_RANDOM = {"count", "lower", "upper", "radius", "velocity", "mass"}


def _parse(raw: Any, name: str, overrides: dict, base_dir: Path) -> Scene:
    if not isinstance(raw, dict):
        raise SceneError(f"the top level must be a mapping, got {type(raw).__name__}")
    raw = _mapping(raw, "", _TOP, set() if "bodies" in raw else {"particles"})
    world = dict(_mapping(raw.get("world", {}), "world", _WORLD))
    world.update({k: v for k, v in overrides.items() if v is not None})
    _mapping(world, "world", _WORLD)
    mat = _mapping(raw.get("material", {}), "material", _MATERIAL)

    gravity = _vec(world.get("gravity", [0.0, 0.0, -9.81]), "world.gravity", limits.GRAVITY_COMPONENT)
    dt = _ranged(world.get("dt", 1.0e-4), "world.dt", limits.DT)
    substeps = world.get("substeps", "auto")
    substeps = None if substeps == "auto" else _int(substeps, "world.substeps", lo=1,
                                                   hi=limits.MAX_SUBSTEPS, what="'auto' or an integer")
    settings = dict(
        gravity=gravity, dt=dt, substeps=substeps,
        solver=_choice(world.get("solver", "dem"), "world.solver", SOLVERS),
        grid=_choice(world.get("grid", "sorted"), "world.grid", GRIDS),
        precision=_choice(world.get("precision", "float32"), "world.precision", PRECISIONS),
        device=_device(world.get("device", "auto"), "world.device"),
        seed=_int(world.get("seed", 0), "world.seed", lo=0, hi=limits.MAX_SEED),
        max_separation_speed=_ranged(world.get("max_separation_speed", 10.0),
                                     "world.max_separation_speed", limits.MAX_SEPARATION_SPEED),
        slots=_slots(world.get("slots_grid", {})),
        restitution=_ranged(mat.get("restitution", 0.5), "material.restitution", limits.RESTITUTION),
        friction=_ranged(mat.get("friction", 0.3), "material.friction", limits.FRICTION),
        stiffness=_ranged(mat.get("stiffness", 1.0e5), "material.stiffness", limits.STIFFNESS),
        density=_ranged(mat.get("density", 1000.0), "material.density", limits.DENSITY),
        planes=_planes(raw.get("planes", []) or []),
        control_sphere=_control_sphere(raw.get("control_sphere")),
        particle_collisions=_bool(_mapping(raw.get("collisions", {}) or {}, "collisions", {"particles"})
                                  .get("particles", True), "collisions.particles"),
    )

    from .scene_colliders import parse_colliders  # it reads this module's readers, as scene_bodies does
    colliders = parse_colliders(raw.get("colliders"), "colliders", base_dir,  # checked before allocating
                                taken={"control_sphere": "the scene's control_sphere:"}
                                if settings["control_sphere"] is not None else {})

    particles = raw.get("particles", [])
    if not isinstance(particles, list):
        _fail("particles", f"must be a list, got {type(particles).__name__}")
    # Validate every item and count its particles first: nothing is generated unless all of them
    # together fit; then generate in order (one generator, so a seed gives the same scene).
    specs = [_particle_item(item, f"particles[{i}]", settings["density"]) for i, item in enumerate(particles)]
    total = sum(s.count for s in specs)
    if total > limits.MAX_PARTICLES:
        _fail("particles", f"{total:,} particles in all, more than {limits.MAX_PARTICLES:,}")
    for s in specs:  # name the item that alone does not fit, if one does not
        _check_particle_budget(s.count, s.path)
    _check_particle_budget(total, "particles")
    rng = np.random.default_rng(settings["seed"])
    parts = [s.build(rng) for s in specs]
    cols = ("position", "velocity", "angular_velocity", "orientation", "radius", "mass")
    shapes = {"position": (0, 3), "velocity": (0, 3), "angular_velocity": (0, 3),
              "orientation": (0, 4), "radius": (0,), "mass": (0,)}
    arrays = {c: (parts[0][c] if len(parts) == 1 else np.concatenate([p[c] for p in parts]))
              if parts else np.zeros(shapes[c]) for c in cols}
    from .scene_bodies import parse_bodies  # it reads this module's readers: imported once they exist
    # A generator of its own, so adding bodies leaves a seed's particles as they were
    bodies = parse_bodies(raw.get("bodies"), "bodies", settings["density"], base_dir,
                          np.random.default_rng([settings["seed"], 1]), total)
    return Scene(**settings, **arrays, source=name, raw=raw, bodies=bodies, colliders=colliders)


def _planes(planes: Any) -> np.ndarray:
    if not isinstance(planes, list):
        _fail("planes", f"must be a list, got {type(planes).__name__}")
    rows = []
    for i, p in enumerate(planes):
        path = f"planes[{i}]"
        p = _mapping(p, path, {"normal", "offset"}, {"normal"})
        n, length = _direction(p["normal"], f"{path}.normal", 3, "must not be zero-length")
        offset = _ranged(p.get("offset", 0.0), f"{path}.offset", limits.COORDINATE)
        # Normalise n and scale the offset with it so n·x + offset = 0 is the same plane.
        offset = _in_range(math.copysign(min(abs(offset) / length, sys.float_info.max), offset),
                           f"{path}.offset", limits.COORDINATE, "offset/|normal| ")
        rows.append(np.concatenate([n, [offset]]))
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def _control_sphere(b: Any) -> dict | None:
    if b is None:
        return None
    b = _mapping(b, "control_sphere", {"position", "radius", "velocity"}, {"position", "radius"})
    return {"position": _vec(b["position"], "control_sphere.position", limits.COORDINATE),
            "velocity": _velocity(b.get("velocity", [0, 0, 0]), "control_sphere.velocity"),
            "radius": _ranged(b["radius"], "control_sphere.radius", limits.RADIUS)}


def _slots(v: Any) -> SlotsGridConfig:
    path = "world.slots_grid"
    v = _mapping(v or {}, path, {"dims", "slots_per_cell", "lower", "cell_size"})
    cfg = SlotsGridConfig()
    if "dims" in v:
        d = v["dims"]
        dims = [d, d, d] if isinstance(d, numbers.Integral) and not isinstance(d, bool) else d
        if not isinstance(dims, list) or len(dims) != 3:
            _fail(f"{path}.dims", f"must be an integer or a list of 3 integers, got {_quote(d)}")
        cfg.dims = tuple(_int(x, f"{path}.dims[{i}]", lo=1) for i, x in enumerate(dims))
    if "slots_per_cell" in v:
        cfg.slots_per_cell = _int(v["slots_per_cell"], f"{path}.slots_per_cell", lo=1)
    slots = math.prod(cfg.dims) * cfg.slots_per_cell  # Python ints: no overflow before the check
    if slots > limits.MAX_SLOTS:
        _fail(path, f"dims {' x '.join(_quote(d) for d in cfg.dims)} x {_quote(cfg.slots_per_cell)} "
                    f"slots per cell = {slots:.3g} slots, more than {limits.MAX_SLOTS:,}")
    if "lower" in v:
        cfg.lower = tuple(_vec(v["lower"], f"{path}.lower", limits.COORDINATE))
    if "cell_size" in v:
        cfg.cell_size = _ranged(v["cell_size"], f"{path}.cell_size", limits.CELL_SIZE)
    return cfg


@dataclass
class _Spec:
    """A validated particles[] item: how many particles it makes, and how to make them."""
    count: int
    build: Any  # rng -> dict of columns
    path: str  # the key a memory refusal names


def _masses(item: dict, path: str, radius: float, density: float):
    """Checks the item's mass (given, or from the density) now; returns radii -> masses."""
    if "mass" in item:
        m = _ranged(item["mass"], f"{path}.mass", limits.MASS)
        return lambda r: np.full(len(r), m)
    _in_range(_sphere_mass(density, radius), path, limits.MASS,
              "mass (from material.density and the radius) ")
    return lambda r: _sphere_mass(density, r)


def _particle_item(item: Any, path: str, density: float) -> _Spec:
    if isinstance(item, dict) and "block" in item:
        _mapping(item, path, {"block"})
        return _generated(item["block"], f"{path}.block", _BLOCK, density, "block")
    if isinstance(item, dict) and "random" in item:
        _mapping(item, path, {"random"})
        return _generated(item["random"], f"{path}.random", _RANDOM, density, "random")
    item = _mapping(item, path, _SPHERE, {"position", "radius"})
    position = _vec(item["position"], f"{path}.position", limits.COORDINATE)
    radius = _ranged(item["radius"], f"{path}.radius", limits.RADIUS)
    q, _ = _direction(item.get("orientation", [0, 0, 0, 1]), f"{path}.orientation", 4,
                      "must be a non-zero quaternion (x y z w)")
    columns = {
        "position": position[None],
        "velocity": _velocity(item.get("velocity", [0, 0, 0]), f"{path}.velocity")[None],
        "angular_velocity": _velocity(item.get("angular_velocity", [0, 0, 0]), f"{path}.angular_velocity",
                                      limits.ANGULAR_SPEED, "angular speed ")[None],
        "orientation": q[None],
        "radius": np.array([radius]),
        "mass": _masses(item, path, radius, density)(np.array([radius])),
    }
    return _Spec(1, lambda rng: columns, path)


def _generated(g: Any, path: str, allowed: set, density: float, kind: str) -> _Spec:
    required = {"lower", "upper", "radius"} | ({"count"} if kind == "random" else set())
    g = _mapping(g, path, allowed, required)
    lower = _vec(g["lower"], f"{path}.lower", limits.COORDINATE)
    upper = _vec(g["upper"], f"{path}.upper", limits.COORDINATE)
    for i in range(3):
        if upper[i] < lower[i]:
            _fail(f"{path}.upper[{i}]", f"must be >= lower[{i}] ({lower[i]:g}), got {upper[i]:g}")
    r = _ranged(g["radius"], f"{path}.radius", limits.RADIUS)
    vel = _velocity(g.get("velocity", [0, 0, 0]), f"{path}.velocity")
    masses = _masses(g, path, r, density)
    if kind == "block":
        spacing = _ranged(g.get("spacing", 2.0 * r), f"{path}.spacing", limits.SPACING)
        jitter = _ranged(g.get("jitter", 0.0), f"{path}.jitter", limits.JITTER)
        shape = block_shape(lower, upper, r, spacing)
        count = math.prod(shape)
        if count > limits.MAX_PARTICLES:
            _fail(path, f"a {' x '.join(f'{n:,}' for n in shape)} lattice: {count:.3g} particles, "
                        f"more than {limits.MAX_PARTICLES:,}")
        make = lambda rng: block_positions(lower, upper, r, spacing, jitter, rng)  # noqa: E731
    else:
        count = _int(g["count"], f"{path}.count", lo=0, hi=limits.MAX_PARTICLES)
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
        }
    return _Spec(count, build, path if kind == "block" else f"{path}.count")
