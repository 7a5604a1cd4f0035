"""What is fixed per scene: the particles' constants, planes, rigid bodies and colliders.

``build_model(scene, device)`` turns a parsed Scene into device arrays; nothing here changes while
the world steps (the cell order permutes the per-particle constants, and ``constants`` is what a
reset writes back).
"""
from __future__ import annotations

import logging

import numpy as np
import warp as wp

from . import limits
from .colliders import Colliders
from .contact_history import HISTORY_SLOTS
from .neighbours.verlet import CAPACITY_MAX, capacity_for
from .material_table import needs_table, rolling_resistance
from .kernel_args import scalar_type
from .rigid_bodies import RigidBodies
from .scene import Scene, SceneError
from .scene.budget import device_budget, memory_available

log = logging.getLogger("impetus_ros.physics")

# Load-time warnings for scenes that run, but hopelessly (see warn_hopeless)
CPU_PARTICLES_WARN = 1_000_000
RADIUS_RATIO_WARN = 20.0
MASS_RATIO_WARN = 1.0e4


def resolve_device(name) -> str:
    """auto, cpu, cuda or cuda:N as a Warp device name; SceneError (key world.device) otherwise."""
    count = wp.get_cuda_device_count()
    if name == "auto":
        return "cuda:0" if count > 0 else "cpu"
    if name == "cpu":
        return name
    if not isinstance(name, str) or not limits.DEVICE_NAME.fullmatch(name):
        raise SceneError(f"world.device: must be auto, cpu, cuda or cuda:N, got {str(name)[:40]!r}")
    if count == 0:
        raise SceneError(f"world.device: {name!r} requested but no CUDA device is available")
    if name != "cuda" and int(name[5:]) >= count:
        raise SceneError(f"world.device: {name!r} requested but only {count} CUDA device(s) exist "
                         f"(cuda:0 .. cuda:{count - 1})")
    return name


def collider_specs(scene: Scene) -> list:
    """The scene's colliders (its control_sphere is the first, as the scene parser puts it)."""
    return list(scene.colliders)


def make_colliders(scene: Scene, precision: str, device: str) -> Colliders:
    specs = collider_specs(scene)
    return Colliders(specs, precision, device, [s.velocity for s in specs])


def owning_array(a: wp.array) -> wp.array:
    """The array whose memory a view (a slice, a strided column) lies in; an array that owns its
    memory is its own. Memory is counted by owners: a view's capacity spans its whole owner."""
    while isinstance(getattr(a, "_ref", None), wp.array):
        a = a._ref
    return a


class ParticleConstants:
    """The per-particle constants on the device: ``radius``, ``inv_mass``, ``inv_inertia``,
    ``inv_mass_t`` (the tangential inverse mass at a contact point, friction's stick limit: 1/m +
    r^2/I for a loose sphere; the body pass writes its spheres' every substep) and ``material``
    (its index in scene.materials, 0 the default; one entry where the scene has no table).

    The four float constants of a particle sit side by side in one ``packed`` row and each name is
    a strided column of it: a contact reads all four of its neighbour's, and this way they come
    in one memory sector instead of four."""

    NAMES = ("radius", "inv_mass", "inv_inertia", "inv_mass_t")

    def __init__(self, values: dict, material: np.ndarray | None, scalar, np_dtype, device: str):
        # what reset writes back (the cell order permutes the rows with the state)
        self.initial_rows = np.stack([values[name] for name in self.NAMES], axis=1).astype(np_dtype)
        self.packed = wp.array(self.initial_rows, dtype=scalar, device=device)
        for k, name in enumerate(self.NAMES):  # (Warp cannot slice an empty array)
            setattr(self, name, self.packed[:, k] if len(self.initial_rows)
                    else wp.zeros(0, dtype=scalar, device=device))
        self.initial_material = (np.zeros(1, np.int32) if material is None else material.astype(np.int32))
        self.material = wp.array(self.initial_material, dtype=wp.int32, device=device)
        self.per_particle_material = material is not None
        self.uniform_row = self._uniform(self.initial_rows)

    @staticmethod
    def _uniform(rows: np.ndarray):
        """The one row every particle has (the step kernel then reads none), else None."""
        if len(rows) and (rows == rows[0]).all():
            return tuple(rows[0].tolist())
        return None

    def rows_written(self):
        """The rows were written from outside (a saved world): whether they are all one again,
        from what the device now holds."""
        self.uniform_row = self._uniform(self.packed.numpy())

    @property
    def arrays(self) -> list:
        """The float arrays, in NAMES order (the order the cell order gathers them in)."""
        return [getattr(self, name) for name in self.NAMES]

    @property
    def int_arrays(self) -> list:
        """The integer arrays the cell order gathers."""
        return [self.material] if self.per_particle_material else []

    def reset(self):
        self.packed.assign(self.initial_rows)
        self.material.assign(self.initial_material)
        self.uniform_row = self._uniform(self.initial_rows)


class Model:
    """Per-particle constants (loose particles first, then the bodies' spheres) on the device, in
    the world's precision; ``mass`` and ``radius`` (loose particles) and the ``*_all`` arrays
    stay on the host in float64."""

    def __init__(self, scene: Scene, device: str):
        self.scene = scene
        self.device = dev = device
        self.precision = scene.precision
        self.scalar = scalar_type(self.precision)
        self.vec3 = wp.types.vector(3, self.scalar)
        self.vec4 = wp.types.vector(4, self.scalar)
        self.np_dtype = np_dtype = np.float64 if self.precision == "float64" else np.float32
        self.count = n = scene.count
        self.mass = scene.mass.astype(np.float64)
        self.radius = scene.radius.astype(np.float64)
        # Rigid bodies' spheres are particles after the loose ones, each with its share of the
        # body's mass (rigid_bodies.py); the contact passes see them all alike.
        self.bodies = None
        self.check_device_memory(n + (scene.bodies.sphere_count if scene.bodies is not None else 0))
        if scene.bodies is not None and scene.bodies.count:
            if scene.solver != "dem":
                raise SceneError("bodies: rigid bodies need world.solver: dem (the impulse "
                                 "solver's one Jacobi pass would apply every sphere's impulse "
                                 "to the whole body at once and overshoot)")
            self.bodies = RigidBodies(scene.bodies, n, self.precision, dev, scene.max_separation_speed)
        spheres = self.bodies.sphere_count if self.bodies else 0
        self.n_all = n + spheres
        self.mass_all = np.concatenate([self.mass, self.bodies.sphere_mass]) if spheres else self.mass
        self.radius_all = np.concatenate([self.radius, self.bodies.sphere_radius]) if spheres else self.radius
        inertia = 0.4 * self.mass_all * self.radius_all ** 2  # solid sphere, 2/5 m r^2
        # each particle's material (the material table's row), where the scene has a table
        material = None
        if needs_table(scene):
            material = np.zeros(self.n_all, dtype=np.int32)
            if scene.particle_material is not None:
                material[:n] = scene.particle_material
            if self.bodies is not None:
                material[n:] = scene.bodies.material[self.bodies.sphere_body]
        self.constants = ParticleConstants(
            {"radius": self.radius_all, "inv_mass": 1.0 / self.mass_all,
             "inv_inertia": 1.0 / inertia, "inv_mass_t": 3.5 / self.mass_all},
            material, self.scalar, np_dtype, dev)
        self.num_planes = len(scene.planes)
        self.planes = wp.array(scene.planes.astype(np_dtype).reshape(-1, 4), dtype=self.vec4,
                               device=dev) if self.num_planes else wp.zeros(1, dtype=self.vec4, device=dev)
        self.r_max = float(self.radius_all.max()) if self.n_all else 0.0
        self.r_min = float(self.radius_all.min()) if self.n_all else 1.0
        self.has_pairs = scene.particle_collisions and self.n_all > 1
        self.colliders = make_colliders(scene, self.precision, dev)

    def device_bytes_per_particle(self) -> int:
        """What the device holds per particle: the engine's arrays, the contact history (dem) and
        a material index where the scene has a material table."""
        scene = self.scene
        scalar = 8 if self.precision == "float64" else 4
        per = limits.BYTES_PER_PARTICLE + (90 if scalar == 8 else 0)
        if scene.solver == "dem":
            springs = 3 * scalar * (2 if rolling_resistance(scene) else 1)
            per += HISTORY_SLOTS * (4 + springs) + 4  # (and which slots hold a key)
            if scene.neighbours == "verlet_list":  # the listed contacts' (and the rebuilt list aside)
                r = scene.radius  # (before the bodies are built: their spheres may be any size)
                entries = (capacity_for(float(r.min()), float(r.max())) if len(r) and scene.bodies is None
                           else CAPACITY_MAX)
                per += entries * (springs + 4) + 8
        return per + (4 if needs_table(scene) else 0)

    def check_device_memory(self, count: int):
        """SceneError (key particles) before anything is allocated when the device cannot hold
        ``count`` particles."""
        if self.device == "cpu":
            free = memory_available()
        else:
            free = wp.get_device(self.device).free_memory
        device_budget(count, self.device_bytes_per_particle(), self.device, free)

    def warn_hopeless(self, stiffness: float, gravity: np.ndarray):
        """Say at load when a scene will run, but hopelessly slowly or wrongly."""
        if not self.n_all:
            return
        if self.device == "cpu" and self.n_all > CPU_PARTICLES_WARN:
            log.warning("%d particles on the CPU: expect seconds per step (one core runs ~2e6 "
                        "particle-steps/s); use device cuda for scenes this big", self.n_all)
        ratio = self.r_max / self.r_min
        if self.has_pairs and ratio > RADIUS_RATIO_WARN:
            log.warning("radius ratio %.3g (%.3g m to %.3g m): the grid cell follows the largest "
                        "radius and the substeps the smallest, so each step walks ~%.3g small "
                        "spheres per query and runs many substeps; expect a very slow run",
                        ratio, self.r_max, self.r_min, min(ratio ** 3, 1e12))
        m_ratio = float(self.mass_all.max() / self.mass_all.min())
        if m_ratio > MASS_RATIO_WARN and np.any(gravity):  # without weight nothing presses
            log.warning("mass ratio %.3g: a contact between the heaviest and the lightest particle "
                        "is as stiff as the light one allows, so a heavy body pressing on a light "
                        "one squeezes it through what it rests on (planes included)", m_ratio)
        if self.scene.solver != "dem":
            return
        # a particle whose weight alone presses one contact past the hard core will sink in
        weight = float(self.mass_all.max()) * float(np.linalg.norm(gravity))
        overlap = weight / stiffness
        if overlap > 0.5 * self.r_min:
            log.warning("heaviest particle (%.3g kg) needs %.3g m of overlap to carry its own weight "
                        "at stiffness %g: more than half the smallest radius (%.3g m); it will sink "
                        "into what it rests on. Raise material.stiffness above %.3g N/m",
                        self.mass_all.max(), overlap, stiffness, self.r_min, weight / (0.1 * self.r_min))


def build_model(scene: Scene, device: str) -> Model:
    return Model(scene, device)
