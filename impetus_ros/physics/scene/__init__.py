"""Scene files: validate a YAML file (or dict) and turn it into plain numpy arrays.

Every error names the key path and the reason (``particles[2].block.radius: must be >= 1e-05 m,
got -1``), so a user never sees a traceback from deep inside the engine. Every number is checked
against its rule in ``limits`` (the same rule World's setters and the node's parameters use), and
a hostile file costs bounded time and memory: it is read up to a size limit, its YAML nodes are
counted as they are read (an alias counts every node it repeats), and the particle count and its
memory are checked before anything is allocated. Imports no Warp: a refused scene is cheap.

The parts: ``file`` reads the text and the YAML, ``readers`` checks single values, ``particles``,
``bodies`` and ``colliders`` parse their lists; this module reads ``world:``, ``material:`` and
``planes:`` and puts the Scene together.
"""
from __future__ import annotations

import logging
import math
import numbers
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import limits
from .bodies import Bodies, parse_bodies
from .budget import check_particle_budget
from .colliders import parse_colliders, parse_control_sphere
from .sensors import parse_sensors
from .file import SceneError, load_yaml, read_text
from .materials import (CONTACT_MODELS, Material, PairRule, material_index, parse_material,
                        parse_materials, parse_pairs)
from .particles import parse_particles, sphere_mass
from .readers import (FINITE, boolean, check_column, choice, device_name, direction, fail, file_name, in_range,
                      integer, mapping, quote, ranged, vector)

log = logging.getLogger("impetus_ros.physics")

__all__ = ["Scene", "SceneError", "SlotsGridConfig", "load_scene", "SOLVERS", "NEIGHBOURS", "PRECISIONS",
           "CONTACT_MODELS"]

SOLVERS = ("dem", "impulse")
# How contacts are found: the Verlet list over the bucket grid, or the seed's fixed slots grid
NEIGHBOURS = ("verlet_list", "slots")
# world.grid, the old key, and what each of its values selects
OLD_GRID_KEY = {"sorted": "verlet_list", "slots": "slots"}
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
    neighbours: str  # NEIGHBOURS
    precision: str
    device: str
    seed: int
    substeps: int | None  # None: automatic (from the stable step of the stiffest contact)
    max_separation_speed: float
    slots: SlotsGridConfig
    restitution: float
    friction: float
    stiffness: float  # linear contact's k_n (its default, unused, under hertz_mindlin)
    density: float
    # material.model and its keys; keyword-only, so they may sit here with defaults
    contact_model: str = field(default="linear", kw_only=True)  # CONTACT_MODELS
    tangential_stiffness_ratio: float = field(default=2.0 / 7.0, kw_only=True)  # k_t / k_n, linear
    youngs_modulus: float = field(default=5.0e7, kw_only=True)  # Pa, hertz_mindlin
    poisson_ratio: float = field(default=0.3, kw_only=True)  # hertz_mindlin
    rolling_friction: float = field(default=0.0, kw_only=True)  # EPSD coefficient, either model; 0: none
    position: np.ndarray  # (N, 3)
    velocity: np.ndarray
    angular_velocity: np.ndarray
    orientation: np.ndarray  # (N, 4) xyzw
    radius: np.ndarray  # (N,)
    mass: np.ndarray
    planes: np.ndarray  # (P, 4): unit normal, offset
    control_sphere: dict | None  # {"position": (3,), "velocity": (3,), "radius": float}; colliders[0] too
    particle_collisions: bool
    source: str = "<dict>"
    raw: dict = field(default_factory=dict, repr=False)
    bodies: Bodies | None = None  # rigid bodies (scene.bodies); None: the scene has none
    colliders: tuple = ()  # ColliderSpecs (scene.colliders): the control sphere's first, then file order
    deprecations: tuple = ()  # what the file wrote in a deprecated way, said once it loaded
    # materials besides the default one (index i + 1; the default, 0, is the fields above), the
    # pairs' overrides, and each particle's material (None: all the default one)
    materials: tuple[Material, ...] = ()
    material_pairs: tuple[PairRule, ...] = ()
    particle_material: np.ndarray | None = None
    # world.initial_state: a saved world (snapshot.py) its particles and bodies come from
    initial_state: Path | None = None
    sensors: tuple = ()  # SensorSpecs (scene.sensors): depth cameras and height maps, file order
    base_dir: Path | None = None  # where its relative paths (mesh files, initial_state) were found

    def material(self, index: int) -> Material:
        """Material ``index``: 0 the default (from the fields above), i + 1 materials[i]."""
        if index == 0:
            return Material(name="default", model=self.contact_model, restitution=self.restitution,
                            friction=self.friction, rolling_friction=self.rolling_friction,
                            stiffness=self.stiffness, tangential_stiffness_ratio=self.tangential_stiffness_ratio,
                            youngs_modulus=self.youngs_modulus, poisson_ratio=self.poisson_ratio,
                            density=self.density)
        return self.materials[index - 1]

    @property
    def count(self) -> int:
        return len(self.radius)

    @property
    def grid(self) -> str:
        """The neighbour search under its old name (world.grid): sorted (the Verlet list) or slots."""
        return {new: old for old, new in OLD_GRID_KEY.items()}[self.neighbours]

    def with_particles(self, position, radius, mass=None, velocity=None, material: str | None = None) -> "Scene":
        """A copy with these particles instead (arrays, for programs that build big scenes; all of
        the default material or the one named; mass defaults to its density). The scene file's
        rules apply to every particle."""
        x = np.asarray(position, dtype=np.float64).reshape(-1, 3)
        n = len(x)
        check_particle_budget(n, "particles")
        k = 0 if material is None else material_index(material, "material", self.materials)
        r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
        check_column(x, limits.COORDINATE, lambda i, k: f"particles[{i}].position[{k}]")
        check_column(r, limits.RADIUS, lambda i, k: f"particles[{i}].radius")
        if mass is None:
            m = sphere_mass(self.material(k).density, r)
            check_column(m, limits.MASS, lambda i, k: f"particles[{i}]",
                         "mass (from material.density and the radius) ")
        else:
            m = np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,)).copy()
            check_column(m, limits.MASS, lambda i, k: f"particles[{i}].mass")
        v = np.zeros((n, 3)) if velocity is None else np.asarray(velocity, np.float64).reshape(n, 3)
        check_column(v, FINITE, lambda i, k: f"particles[{i}].velocity[{k}]")
        speed = np.hypot(np.hypot(v[:, 0], v[:, 1]), v[:, 2])  # hypot: no overflow for 1e300
        check_column(speed, limits.SPEED, lambda i, k: f"particles[{i}].velocity", "speed ")
        return replace(self, position=x, velocity=v, angular_velocity=np.zeros((n, 3)),
                       orientation=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), radius=r, mass=m,
                       particle_material=np.full(n, k, dtype=np.int32) if k else None)


def load_scene(source: str | Path | dict, *, base_dir: Path | None = None, **world_overrides) -> Scene:
    """Read a scene from a YAML path or a dict; ``world_overrides`` replace ``world.*`` keys;
    ``base_dir``: where a dict's relative mesh files are (default: the working directory)."""
    if isinstance(source, dict):
        raw, name, base_dir = source, "<dict>", Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        name, base_dir = str(source), Path(source).absolute().parent  # mesh files are found here
        try:
            raw = load_yaml(read_text(Path(source)))
        except SceneError as exc:
            raise SceneError(f"{name}: {exc}") from None
    try:
        scene = _parse(raw, name, world_overrides, base_dir)
    except SceneError as exc:
        if name != "<dict>":
            raise SceneError(f"{name}: {exc}") from None
        raise
    for line in scene.deprecations:  # after the checks: a refused file says one thing only
        log.warning("%s: %s", name, line)
    return scene


# ---- the schema ---------------------------------------------------------------------------------

_TOP = {"world", "material", "materials", "material_pairs", "particles", "bodies", "planes", "control_sphere",
        "collisions", "colliders", "sensors"}
_WORLD = {"gravity", "dt", "solver", "neighbours", "grid", "precision", "device", "seed", "substeps",
          "max_separation_speed", "slots_grid", "initial_state"}


def _parse(raw: Any, name: str, overrides: dict, base_dir: Path) -> Scene:
    if not isinstance(raw, dict):
        raise SceneError(f"the top level must be a mapping, got {type(raw).__name__}")
    bed = isinstance(raw.get("world"), dict) and "initial_state" in raw["world"]
    raw = mapping(raw, "", _TOP, set() if "bodies" in raw or bed else {"particles"})
    for key in ("particles", "bodies"):
        if bed and key in raw:
            fail(key, "comes from world.initial_state (the saved world's particles and bodies): "
                      "remove the key, or world.initial_state")
    world = dict(mapping(raw.get("world", {}), "world", _WORLD))
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if overrides.keys() & {"grid", "neighbours"}:  # either key replaces the file's choice
        world.pop("grid", None)
        world.pop("neighbours", None)
    world.update(overrides)
    mapping(world, "world", _WORLD)
    notes = []
    settings = _world(world, notes)
    settings["initial_state"] = _initial_state(world, base_dir)
    default = parse_material(raw.get("material", {}), "material")
    named = list(parse_materials(raw.get("materials"), default))
    pairs = parse_pairs(raw.get("material_pairs"), tuple(named))
    settings.update(_material(default))
    settings.update(
        planes=_planes(raw.get("planes", []) or []),
        control_sphere=parse_control_sphere(raw.get("control_sphere")),
        particle_collisions=boolean(mapping(raw.get("collisions", {}) or {}, "collisions", {"particles"})
                                    .get("particles", True), "collisions.particles"),
    )
    names = tuple(named)  # what material: NAME may refer to (bodies may derive more)
    colliders = parse_colliders(raw.get("colliders"), "colliders", base_dir,  # checked before allocating
                                control_sphere=settings["control_sphere"], materials=names)
    arrays = parse_particles(raw.get("particles", []), "particles", default, settings["seed"], names)
    own = arrays.pop("material")
    # A generator of its own, so adding bodies leaves a seed's particles as they were
    bodies = parse_bodies(raw.get("bodies"), "bodies", default, base_dir,
                          np.random.default_rng([settings["seed"], 1]), len(arrays["radius"]), named)
    body_count = None if bed else (bodies.count if bodies is not None else 0)  # a bed's: in its file
    sensors = parse_sensors(raw.get("sensors"), "sensors", colliders, body_count)
    return Scene(**settings, **arrays, source=name, raw=raw, bodies=bodies, colliders=colliders,
                 deprecations=tuple(notes), materials=tuple(named), material_pairs=pairs,
                 particle_material=own if own.any() else None, sensors=sensors, base_dir=base_dir.absolute())


def _world(world: dict, notes: list) -> dict:
    """The ``world:`` keys as Scene fields."""
    substeps = world.get("substeps", "auto")
    return dict(
        gravity=vector(world.get("gravity", [0.0, 0.0, -9.81]), "world.gravity", limits.GRAVITY_COMPONENT),
        dt=ranged(world.get("dt", 1.0e-4), "world.dt", limits.DT),
        substeps=None if substeps == "auto" else integer(substeps, "world.substeps", lo=1,
                                                         hi=limits.MAX_SUBSTEPS, what="'auto' or an integer"),
        solver=choice(world.get("solver", "dem"), "world.solver", SOLVERS),
        neighbours=_neighbours(world, notes),
        precision=choice(world.get("precision", "float32"), "world.precision", PRECISIONS),
        device=device_name(world.get("device", "auto"), "world.device"),
        seed=integer(world.get("seed", 0), "world.seed", lo=0, hi=limits.MAX_SEED),
        max_separation_speed=ranged(world.get("max_separation_speed", 10.0),
                                    "world.max_separation_speed", limits.MAX_SEPARATION_SPEED),
        slots=_slots(world.get("slots_grid", {})),
    )


def _material(mat: Material) -> dict:
    """The default material as the Scene's fields."""
    return dict(restitution=mat.restitution, friction=mat.friction, stiffness=mat.stiffness,
                density=mat.density, contact_model=mat.model,
                tangential_stiffness_ratio=mat.tangential_stiffness_ratio,
                youngs_modulus=mat.youngs_modulus, poisson_ratio=mat.poisson_ratio,
                rolling_friction=mat.rolling_friction)


def _initial_state(world: dict, base_dir: Path) -> Path | None:
    """world.initial_state: a saved world's file, relative to the scene file (its content is
    checked when the World is built)."""
    if "initial_state" not in world:
        return None
    name = file_name(world["initial_state"], "world.initial_state")
    p = (base_dir / name).expanduser().absolute()
    if not p.is_file():
        fail("world.initial_state", f"{p}: {'not a regular file' if p.exists() else 'no such file'}"
                                    " (a saved world: impetus-sim --settle --save, or World.save_state)")
    return p


def _neighbours(world: dict, notes: list) -> str:
    """world.neighbours; world.grid (sorted | slots) is still read, with a deprecation note."""
    if "grid" not in world:
        if world.get("neighbours") == "sorted":
            fail("world.neighbours", "must be one of verlet_list, slots, got 'sorted' (world.grid: "
                                     "sorted was the old spelling of neighbours: verlet_list)")
        return choice(world.get("neighbours", "verlet_list"), "world.neighbours", NEIGHBOURS)
    old = choice(world["grid"], "world.grid", tuple(OLD_GRID_KEY))
    new = OLD_GRID_KEY[old]
    if "neighbours" in world and choice(world["neighbours"], "world.neighbours", NEIGHBOURS) != new:
        fail("world.grid", f"{old!r} selects neighbours {new!r}, but world.neighbours says "
                           f"{world['neighbours']!r}: give world.neighbours alone")
    notes.append(f"world.grid is deprecated: write world.neighbours: {new} (grid: {old} selects it)")
    return new


def _planes(planes: Any) -> np.ndarray:
    if not isinstance(planes, list):
        fail("planes", f"must be a list, got {type(planes).__name__}")
    rows = []
    for i, p in enumerate(planes):
        path = f"planes[{i}]"
        p = mapping(p, path, {"normal", "offset"}, {"normal"})
        n, length = direction(p["normal"], f"{path}.normal", 3, "must not be zero-length")
        offset = ranged(p.get("offset", 0.0), f"{path}.offset", limits.COORDINATE)
        # Normalise n and scale the offset with it so n·x + offset = 0 is the same plane.
        offset = in_range(math.copysign(min(abs(offset) / length, sys.float_info.max), offset),
                          f"{path}.offset", limits.COORDINATE, "offset/|normal| ")
        rows.append(np.concatenate([n, [offset]]))
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def _slots(v: Any) -> SlotsGridConfig:
    path = "world.slots_grid"
    v = mapping(v or {}, path, {"dims", "slots_per_cell", "lower", "cell_size"})
    cfg = SlotsGridConfig()
    if "dims" in v:
        d = v["dims"]
        dims = [d, d, d] if isinstance(d, numbers.Integral) and not isinstance(d, bool) else d
        if not isinstance(dims, list) or len(dims) != 3:
            fail(f"{path}.dims", f"must be an integer or a list of 3 integers, got {quote(d)}")
        cfg.dims = tuple(integer(x, f"{path}.dims[{i}]", lo=1) for i, x in enumerate(dims))
    if "slots_per_cell" in v:
        cfg.slots_per_cell = integer(v["slots_per_cell"], f"{path}.slots_per_cell", lo=1)
    slots = math.prod(cfg.dims) * cfg.slots_per_cell  # Python ints: no overflow before the check
    if slots > limits.MAX_SLOTS:
        fail(path, f"dims {' x '.join(quote(d) for d in cfg.dims)} x {quote(cfg.slots_per_cell)} "
                   f"slots per cell = {slots:.3g} slots, more than {limits.MAX_SLOTS:,}")
    if "lower" in v:
        cfg.lower = tuple(vector(v["lower"], f"{path}.lower", limits.COORDINATE))
    if "cell_size" in v:
        cfg.cell_size = ranged(v["cell_size"], f"{path}.cell_size", limits.CELL_SIZE)
    return cfg
