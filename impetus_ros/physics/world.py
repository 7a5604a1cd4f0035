"""The particle world: a scene's model (radius, mass, inertia), its state, and the step loop.

Model/state/solver split in the manner of Newton: the model is fixed per scene, the state is
double-buffered (every step reads one buffer and writes the other), and the step kernel is a
generated variant holding only the passes the scene needs (see ``world.stages``).
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

from . import api_values, limits
from .cell_order import CellOrder
from .colliders import Colliders
from .contact_law import BOUNCE_TABLE_SIZE, bounce_table, critical_dt, damping_for_restitution
from .grids import SlotsGrid, SortedGrid
from .kernel_args import arg_structs, fill
from .neighbour_list import SKIN_FRACTION, NeighbourList
from .particle_sums import ParticleSums
from .rigid_bodies import RigidBodies
from .scene import Scene, SceneError, load_scene
from .scene_colliders import ColliderSpec
from .step_kernels import (BLOCK_DIM, COUNT_MASK, FAULT_NON_FINITE, INT_MAX, MAX_REGISTERS,
                           RELEASE_BIT, Variant, make_status_kernel, make_step_kernel, scalar_type)

log = logging.getLogger("impetus_ros.physics")

# Automatic substeps keep the step at this fraction of the stable limit of the stiffest contact:
# a particle in a pile feels several springs at once, which lowers the limit below the one-spring value.
STABILITY_SAFETY = 0.5
PAIR_CAPACITY = 1 << 16
# Radii of the smallest particle a pair may close in by per substep: a quarter of the hard core,
# so nothing tunnels and a fast impact's bounce off the hard core is resolved in several substeps.
MAX_TRAVEL = 0.125
MAX_SUBSTEPS = limits.MAX_SUBSTEPS
# Load-time warnings for scenes that run but hopelessly (see _warn_hopeless)
CPU_PARTICLES_WARN = 1_000_000
# Particle state is put back in cell order once the neighbour list was rebuilt this often since
# the last time (each rebuild: some particle moved half the skin)
REORDER_AFTER_REBUILDS = 16
# Recorded graphs of whole steps: the most steps one graph holds, and the graphs kept (a step
# call of n steps replays graphs of the powers of two that sum to n)
GRAPH_STEPS = 64
GRAPH_CACHE = 32
# A chunk of steps is recorded once it has run this often with the same settings: recording costs
# ~10x a plain run (on the CPU), so a chunk size a call uses only once is not worth it
RECORD_AFTER = 2
RADIUS_RATIO_WARN = 20.0
MASS_RATIO_WARN = 1.0e4


class SimulationFault(FloatingPointError):
    """The state can no longer be trusted; the message names the step, the particle and why.
    Stepping must stop (a caller may reset)."""


class NonFiniteStateError(SimulationFault):
    """The state became NaN/Inf; names the first step and a particle bad at that step."""


class RunawayStateError(SimulationFault):
    """A finite but absurd speed (past limits.RUNAWAY_SPEED): an instability, not physics."""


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


class _State:
    """One buffer of per-particle state in the world's precision."""

    def __init__(self, n: int, precision: str, device: str):
        scalar = scalar_type(precision)
        vec3 = wp.types.vector(3, scalar)
        self.x = wp.zeros(n, dtype=vec3, device=device)
        self.v = wp.zeros(n, dtype=vec3, device=device)
        self.w = wp.zeros(n, dtype=vec3, device=device)
        self.q = wp.zeros(n, dtype=wp.types.quaternion(scalar), device=device)
        self.ncontact = wp.zeros(n, dtype=wp.int32, device=device)
        self.stale = wp.ones(1, dtype=wp.int32, device=device)  # neighbour_list.py: rebuild first
        self.clock = wp.zeros(1, dtype=wp.int32, device=device)  # steps done (the step kernel counts)


@dataclass(frozen=True)
class LaunchSettings:
    """How the step is launched.

    graphs, max_registers and block_dim leave the physics bit for bit as it is. graphs: record
    each step call's launches once as a graph (CUDA graph; Warp's CPU capture) and replay it,
    instead of one Python launch per kernel; None: on CUDA only (on the CPU recording costs ~10x
    a plain run and replaying gains little but for the tiniest scenes). max_registers and
    block_dim: the step kernel's register cap and threads a block on CUDA (see
    step_kernels.MAX_REGISTERS). neighbour_list: a sorted grid's contacts come from a neighbour list with a skin
    (neighbour_list.py) instead of each step's walk of 27 cells, and the particles' state is kept
    in cell order (cell_order.py): the same contacts, summed in another order (so not bit for
    bit)."""
    graphs: bool | None = None
    max_registers: int | None = MAX_REGISTERS
    block_dim: int = BLOCK_DIM
    neighbour_list: bool = True


# How steps were launched before graphs, the register cap and the neighbour list (benchmarks
# compare against it)
PLAIN_LAUNCH = LaunchSettings(graphs=False, max_registers=None, block_dim=256, neighbour_list=False)


class World:
    def __init__(self, scene: Scene, device: str | None = None,
                 launch: LaunchSettings | None = None):
        wp.init()
        self.launch = launch or LaunchSettings()
        self.scene = scene
        self.device = resolve_device(device or scene.device)
        self._use_graphs = (self.launch.graphs if self.launch.graphs is not None
                            else self.device.startswith("cuda"))
        self.precision = scene.precision
        self.scalar = scalar_type(self.precision)
        self.vec3 = wp.types.vector(3, self.scalar)
        self.vec4 = wp.types.vector(4, self.scalar)
        self.count = n = scene.count
        np_dtype = np.float64 if self.precision == "float64" else np.float32
        self._np = np_dtype

        # ---- model: fixed per scene -----------------------------------------------------------
        dev = self.device
        self.mass = scene.mass.astype(np.float64)
        self.radius = scene.radius.astype(np.float64)
        # Rigid bodies' spheres are particles after the loose ones, each with its share of the
        # body's mass (rigid_bodies.py); the contact passes see them all alike.
        self.bodies = None
        if scene.bodies is not None and scene.bodies.count:
            if scene.solver != "dem":
                raise SceneError("bodies: rigid bodies need world.solver: dem (the impulse "
                                 "solver's one Jacobi pass would apply every sphere's impulse "
                                 "to the whole body at once and overshoot)")
            self.bodies = RigidBodies(scene.bodies, n, self.precision, dev)
        spheres = self.bodies.sphere_count if self.bodies else 0
        self._n_all = n + spheres
        self._mass_all = np.concatenate([self.mass, self.bodies.sphere_mass]) if spheres else self.mass
        self._radius_all = np.concatenate([self.radius, self.bodies.sphere_radius]) if spheres else self.radius
        inertia = 0.4 * self._mass_all * self._radius_all ** 2  # solid sphere, 2/5 m r^2
        self._radius = wp.array(self._radius_all.astype(np_dtype), dtype=self.scalar, device=dev)
        self._inv_mass = wp.array((1.0 / self._mass_all).astype(np_dtype), dtype=self.scalar, device=dev)
        self._inv_inertia = wp.array((1.0 / inertia).astype(np_dtype), dtype=self.scalar, device=dev)
        # tangential inverse mass at a contact point (friction's stick limit): 1/m + r^2/I for a
        # loose sphere; body spheres' are written by the body pass every substep
        self._inv_mass_t = wp.array((3.5 / self._mass_all).astype(np_dtype), dtype=self.scalar, device=dev)
        # own friction coefficients (bodies' material overrides), -1 where material.friction applies
        own = np.full(self._n_all, -1.0)
        if self.bodies is not None:
            body_mu = scene.bodies.friction[self.bodies.sphere_body]
            own[n:] = np.where(np.isnan(body_mu), -1.0, body_mu)
        self._max_own_friction = float(own.max()) if len(own) else -1.0
        self._friction_of = wp.array(own.astype(np_dtype), dtype=self.scalar, device=dev)
        # what reset writes back into the per-particle constants (the cell order permutes them)
        self._constants = [(self._radius, self._radius_all.astype(np_dtype)),
                           (self._inv_mass, (1.0 / self._mass_all).astype(np_dtype)),
                           (self._inv_inertia, (1.0 / inertia).astype(np_dtype)),
                           (self._inv_mass_t, (3.5 / self._mass_all).astype(np_dtype)),
                           (self._friction_of, own.astype(np_dtype))]
        self._planes = wp.array(scene.planes.astype(np_dtype).reshape(-1, 4), dtype=self.vec4,
                                device=dev) if len(scene.planes) else wp.zeros(1, dtype=self.vec4, device=dev)
        self.r_max = float(self._radius_all.max()) if self._n_all else 0.0
        self.gravity = np.array(scene.gravity, dtype=np.float64)
        self.restitution = scene.restitution
        self._zeta_for = None
        self.friction = scene.friction
        self.stiffness = scene.stiffness
        self.v_cap = scene.max_separation_speed

        self._has_pairs = scene.particle_collisions and self._n_all > 1
        self._grid = None
        self._neighbours = None
        if self._has_pairs:
            if scene.grid == "sorted" and self.launch.neighbour_list:  # it builds its own grid
                skin = SKIN_FRACTION * float(self._radius_all.min())
                self._neighbours = NeighbourList(self._n_all, skin, self.r_max, self.precision,
                                                 dev, bodies=self.bodies is not None)
            elif scene.grid == "sorted":
                self._grid = SortedGrid(self._n_all, 2.0 * self.r_max, self.precision, dev)
            else:
                self._grid = self._make_slots_grid(scene)
        self._cell_order = None
        if self._neighbours is not None and n > 1:
            self._cell_order = CellOrder(n, self._n_all, self.precision, dev)

        # ---- state: double-buffered -----------------------------------------------------------
        self._a = _State(self._n_all, self.precision, dev)
        self._b = _State(self._n_all, self.precision, dev)
        self._penetration = wp.zeros(max(self._n_all, 1), dtype=self.scalar, device=dev)
        self._sums = ParticleSums(dev)
        self.colliders = self._make_colliders(scene)
        # the hard core's bounce tables: the scene's restitution first, then one per collider with
        # its own (fixed size: recorded launches keep this array)
        own_e = [c.restitution for c in self.colliders.specs if np.isfinite(c.restitution)]
        self._bounce = wp.zeros((1 + len(own_e)) * BOUNCE_TABLE_SIZE, dtype=self.scalar, device=dev)
        self._set_contact_materials()
        self._bad = wp.array([INT_MAX, INT_MAX, 0], dtype=wp.int32, device=dev)  # step, particle, kind
        self._status = wp.zeros(6, dtype=wp.float64, device=dev)  # see make_status_kernel
        self._fault = (INT_MAX, INT_MAX, 0)  # the last status read: step, particle, kind
        self._travel = wp.zeros(1, dtype=self.scalar, device=dev)
        self._pairs = wp.zeros(1, dtype=wp.vec2i, device=dev)
        self._pair_count = wp.zeros(1, dtype=wp.int32, device=dev)
        self._dummy_i32 = wp.zeros(1, dtype=wp.int32, device=dev)
        self._dummy_vec3 = wp.zeros(1, dtype=self.vec3, device=dev)
        # the step's BodyArgs (its arrays are fixed; without bodies, dummies no sphere refers to)
        body_structs = arg_structs(self.precision).bodies
        self._bod = (self.bodies.kernel_args(body_structs) if self.bodies is not None else fill(
            body_structs, first_sphere=self.count, sphere_body=self._dummy_i32,
            x=self._dummy_vec3, force=self._dummy_vec3, torque=self._dummy_vec3,
            touching=self._dummy_i32))
        self._state_version = 0  # counts the changes of the state (steps, resets)
        self._gathered = None  # (state version, device_arrays in particle order)
        self._launches = {}  # recorded step launches, per (variant, source, destination buffer)
        self._graphs = {}  # recorded graphs of steps (see _replay), oldest first
        self._runs = {}  # how often each chunk of steps ran before it was recorded
        self._loaded = set()  # (variant, moving) run once without a graph: its kernels are loaded
        self._dt = scene.dt
        self.base_substeps = self._choose_substeps(scene.substeps, scene.dt)
        self.substeps = self.base_substeps
        self.r_min = float(self._radius_all.min()) if self._n_all else 1.0
        self._warn_hopeless()
        self.reset()

    @staticmethod
    def _collider_specs(scene: Scene) -> list:
        """The scene's colliders; its control_sphere is one more, a kinematic sphere named
        control_sphere with the scene's material."""
        specs = list(getattr(scene, "colliders", ()) or ())
        ball = scene.control_sphere
        if ball is not None:
            specs.insert(0, ColliderSpec(
                name="control_sphere", kind="sphere", params={"radius": ball["radius"]},
                position=np.asarray(ball["position"], dtype=np.float64),
                orientation=np.array([0.0, 0.0, 0.0, 1.0]), mode="kinematic",
                restitution=math.nan, friction=math.nan))
        return specs

    def _make_colliders(self, scene: Scene) -> Colliders:
        specs = self._collider_specs(scene)
        v0 = np.zeros((len(specs), 3))
        if scene.control_sphere is not None:
            v0[0] = scene.control_sphere["velocity"]
        return Colliders(specs, self.precision, self.device, v0)

    def _set_contact_materials(self):
        """Bounce tables, damping and friction of every contact kind, from the scene's material and
        the colliders' own (called at load and whenever restitution or friction change)."""
        tables, offset_of = [bounce_table(self.restitution)], {}
        e, zeta, mu, boff = [], [], [], []
        for c in self.colliders.specs:
            ec = float(c.restitution) if np.isfinite(c.restitution) else self.restitution
            if ec != self.restitution and ec not in offset_of:
                offset_of[ec] = len(tables) * BOUNCE_TABLE_SIZE
                tables.append(bounce_table(ec))
            e.append(ec)
            zeta.append(self._zeta(ec))
            mu.append(float(c.friction) if np.isfinite(c.friction) else -1.0)
            boff.append(offset_of.get(ec, 0))
        flat = np.concatenate(tables)
        self._bounce[: len(flat)].assign(flat.astype(self._np))
        self.colliders.set_materials(np.array(e), np.array(zeta), np.array(mu), np.array(boff))

    @classmethod
    def from_scene(cls, source: str | Path | dict | Scene, device: str | None = None,
                   launch: LaunchSettings | None = None, **world_overrides) -> "World":
        scene = source if isinstance(source, Scene) else load_scene(source, **world_overrides)
        return cls(scene, device=device, launch=launch)

    # ---- setup helpers ------------------------------------------------------------------------
    def _make_slots_grid(self, scene: Scene) -> SlotsGrid:
        cfg = scene.slots
        cell = cfg.cell_size or 2.0 * self.r_max
        if cell < 2.0 * self.r_max:
            raise SceneError(f"world.slots_grid.cell_size: must be >= the largest diameter "
                             f"({2.0 * self.r_max:g}) for a 27-cell search, got {cell:g}")
        dims = np.array(cfg.dims)
        if cfg.lower is not None:
            lower = np.array(cfg.lower)
        else:  # centred on the initial particles (and bodies)
            x = scene.position
            if scene.bodies is not None:
                x = np.concatenate([x, scene.bodies.position])
            centre = 0.5 * (x.min(axis=0) + x.max(axis=0))
            lower = centre - 0.5 * dims * cell
        return SlotsGrid(cfg.dims, cfg.slots_per_cell, lower, cell, self.precision, self.device)

    def _warn_hopeless(self):
        """Say at load when a scene will run, but hopelessly slowly or wrongly."""
        if not self._n_all:
            return
        if self.device == "cpu" and self._n_all > CPU_PARTICLES_WARN:
            log.warning("%d particles on the CPU: expect seconds per step (one core runs ~2e6 "
                        "particle-steps/s); use device cuda for scenes this big", self._n_all)
        ratio = self.r_max / self.r_min
        if self._has_pairs and ratio > RADIUS_RATIO_WARN:
            log.warning("radius ratio %.3g (%.3g m to %.3g m): the grid cell follows the largest "
                        "radius and the substeps the smallest, so each step walks ~%.3g small "
                        "spheres per query and runs many substeps; expect a very slow run",
                        ratio, self.r_max, self.r_min, min(ratio ** 3, 1e12))
        m_ratio = float(self._mass_all.max() / self._mass_all.min())
        if m_ratio > MASS_RATIO_WARN:
            log.warning("mass ratio %.3g: a contact between the heaviest and the lightest particle "
                        "is as stiff as the light one allows, so a heavy body pressing on a light "
                        "one squeezes it through what it rests on (planes included)", m_ratio)
        self._warn_heavy_load()

    def _warn_heavy_load(self):
        """A particle whose weight alone presses one contact past the hard core will sink in."""
        if self.scene.solver != "dem":
            return
        weight = float(self._mass_all.max()) * float(np.linalg.norm(self.gravity))
        overlap = weight / self.stiffness
        if overlap > 0.5 * self.r_min:
            log.warning("heaviest particle (%.3g kg) needs %.3g m of overlap to carry its own weight "
                        "at stiffness %g: more than half the smallest radius (%.3g m); it will sink "
                        "into what it rests on. Raise material.stiffness above %.3g N/m",
                        self._mass_all.max(), overlap, self.stiffness, self.r_min, weight / (0.1 * self.r_min))

    def stable_dt(self, restitution: float | None = None) -> float:
        """Stable step of the stiffest contact (dem), at the world's restitution or the one given
        (the damping it implies lowers the limit); infinite for the impulse solver."""
        if self.scene.solver != "dem" or self._n_all == 0:
            return math.inf
        m = float(self._mass_all.min())
        m_eff = 0.5 * m if self._has_pairs else m  # two of the lightest particles
        limit = critical_dt(self.stiffness, m_eff, self._zeta(restitution))
        for c in self.colliders.specs:  # a collider's own restitution damps its contacts
            if np.isfinite(c.restitution):
                limit = min(limit, critical_dt(self.stiffness, m, self._zeta(float(c.restitution))))
        return limit

    def _choose_substeps(self, requested: int | None, dt: float,
                         restitution: float | None = None, quiet: bool = False) -> int:
        """Substeps for ``dt``: the requested count if it is stable, else automatic; SceneError
        (key world.dt) when no count up to MAX_SUBSTEPS is stable."""
        limit = self.stable_dt(restitution)
        need = dt / limit if math.isfinite(limit) else 0.0
        if requested is not None:
            if need > requested:
                raise SceneError(
                    f"world.dt: dt/substeps = {dt / requested:.3g} s exceeds the stable limit "
                    f"{limit:.3g} s of the stiffest contact (stiffness {self.stiffness:g}, lightest "
                    f"mass {self._mass_all.min():.3g} kg); use substeps >= {math.ceil(need)} or 'auto'")
            return requested
        n = max(1, math.ceil(need / STABILITY_SAFETY)) if need < 1e12 else math.inf
        if n > MAX_SUBSTEPS:
            raise SceneError(
                f"world.dt: dt {dt:.3g} s needs {n:.3g} substeps of the stable limit {limit:.3g} s "
                f"(stiffness {self.stiffness:g}, lightest mass {self._mass_all.min():.3g} kg), more than "
                f"{MAX_SUBSTEPS}: lower dt or the stiffness, or raise the lightest mass")
        if n > 1 and not quiet:
            log.info("dt %.3g s is above %.0f%% of the stable limit %.3g s: running %d substeps of %.3g s",
                     dt, 100 * STABILITY_SAFETY, limit, n, dt / n)
        return n

    def _zeta(self, restitution: float | None = None) -> float:
        e = self.restitution if restitution is None else restitution
        if e != self.restitution:
            return damping_for_restitution(e)
        # damping_for_restitution bisects: cache it per restitution value (set_material changes it)
        if self._zeta_for != e:
            self._zeta_value, self._zeta_for = damping_for_restitution(e), e
        return self._zeta_value

    # ---- public API ---------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self._dt

    @property
    def dt_sub(self) -> float:
        return self._dt / self.substeps

    @property
    def has_control_sphere(self) -> bool:
        return self.scene.control_sphere is not None

    @property
    def control_sphere_radius(self) -> float | None:
        return self.scene.control_sphere["radius"] if self.has_control_sphere else None

    @property
    def planes(self) -> np.ndarray:
        """(P, 4) unit normal and offset of each plane n.x + offset = 0 (a copy)."""
        return self.scene.planes.copy()

    def configure(self, *, dt: float | None = None, restitution: float | None = None,
                  friction: float | None = None, gravity=None, dry_run: bool = False):
        """Change several settings at once, checked together as they will be (a new restitution
        changes the damping and so the stable step a new dt is checked against). Raises
        ValueError with the reason and changes nothing if any is refused; ``dry_run`` only checks.
        Takes effect at the next step."""
        new_dt = self._dt if dt is None else limits.DT.check(dt, "dt")
        e = self.restitution if restitution is None else limits.RESTITUTION.check(restitution, "restitution")
        mu = self.friction if friction is None else limits.FRICTION.check(friction, "friction")
        g = self.gravity
        if gravity is not None:
            g = np.asarray(gravity, dtype=np.float64).reshape(-1)
            if g.shape != (3,):
                raise ValueError(f"gravity must be 3 values, got {g.size}")
            for i, c in enumerate(g):
                limits.GRAVITY_COMPONENT.check(float(c), f"gravity[{i}]")
        try:
            substeps = self._choose_substeps(self.scene.substeps, new_dt, e, quiet=dry_run)
        except SceneError as exc:
            why = str(exc).removeprefix("world.dt: ")
            if restitution is not None and e != self.restitution:
                why = f"with restitution {e:g} (it sets the damping): {why}"
            raise ValueError(why) from None
        if dry_run:
            return
        changed = e != self.restitution
        self._dt, self.base_substeps = float(new_dt), substeps
        self.restitution, self.friction, self.gravity = float(e), float(mu), g.copy()
        if changed:
            self._set_contact_materials()
        self._speed_substeps()

    def set_dt(self, dt: float):
        """New physics step; substeps follow the scene's rule (auto, or refused past the limit)."""
        self.configure(dt=dt)

    def variant(self, record_pairs: bool = False) -> Variant:
        planes = len(self.scene.planes) > 0
        kinds = self.colliders.kinds
        own_mu = max([self._max_own_friction] + [float(c.friction) for c in self.colliders.specs
                                                 if np.isfinite(c.friction)])
        return Variant(
            solver=self.scene.solver, precision=self.precision,
            planes=planes, colliders=kinds, particles=self._has_pairs,
            friction=(self.friction > 0.0 or own_mu > 0.0)
            and (planes or bool(kinds) or self._has_pairs),  # needs a contact
            grid=self.scene.grid if self._has_pairs else "none",
            record_pairs=record_pairs, bodies=self.bodies is not None,
            materials=self._max_own_friction >= 0.0,
            neighbours="list" if self._neighbours is not None else "walk")

    @property
    def stages(self) -> list[str]:
        """Names of the passes one step runs, in order."""
        if self._n_all == 0:
            return []
        if self._neighbours is not None:  # it builds its own grid, when it rebuilds
            stages = [self._neighbours.name]
        else:
            stages = [self._grid.name] if self._grid is not None else []
        stages.append(self.variant().name)
        if self.bodies is not None:
            stages += ["integrate_bodies", "place_body_spheres"]
        return stages

    def reset(self):
        """Back to the scene's initial state; ``time`` restarts at 0."""
        s, np_dtype, loose = self.scene, self._np, self._loose
        self._state_version += 1
        if self._cell_order is not None:  # back to scene order, then sorted at the first step
            self._cell_order.reset()
            for array, values in self._constants:
                array.assign(values)
            self._reorder_due = True
            self._builds_at_reorder = 0
        if self._neighbours is not None:
            self._neighbours.builds.zero_()
        loose(self._a.x).assign(s.position.astype(np_dtype))
        loose(self._a.v).assign(s.velocity.astype(np_dtype))
        loose(self._a.w).assign(s.angular_velocity.astype(np_dtype))
        loose(self._a.q).assign(s.orientation.astype(np_dtype))
        if self.bodies is not None:
            self.bodies.reset()
            self.bodies.place(self._a, self._inv_mass, self._inv_mass_t)
        # every particle starts released; the dry run below keeps that where an initial overlap holds
        # more spring energy than RELEASE_END of the cap (an overlap no approach made)
        self._a.ncontact.fill_(int(RELEASE_BIT))
        self._moved()
        self._bad.assign(np.array([INT_MAX, INT_MAX, 0], dtype=np.int32))
        self._fault = (INT_MAX, INT_MAX, 0)
        self._penetration.zero_()
        self.steps = 0
        self._a.clock.zero_()
        self._b.clock.zero_()
        self.time = 0.0
        speeds = np.linalg.norm(s.velocity, axis=1) if self.count else np.zeros(1)
        self._max_speed = max(float(speeds.max()), self.bodies.max_speed() if self.bodies else 0.0)
        self._dropped = 0
        self.colliders.reset(self.time)
        self.colliders.upload()
        if self._n_all and (self._has_pairs or len(s.planes) or self.colliders.count):
            # Count the initial contacts (a dry run into the spare buffer): the first step then
            # splits its limits over them like every later step does.
            self._launch(self.variant(), self._a, self._b, self.dt_sub)
            wp.copy(self._a.ncontact, self._b.ncontact)
            self._penetration.zero_()
            if self.bodies is not None:
                self.bodies.clear_loads()
            # a bad initial state is the first real step's to report (in that step's order of
            # the particles: the first step may put them in cell order)
            self._bad.assign(np.array([INT_MAX, INT_MAX, 0], dtype=np.int32))
        else:
            self._a.ncontact.zero_()

    def set_control_sphere(self, position, velocity=None):
        """Move the kinematic control sphere (the collider ``control_sphere``). ``velocity`` None:
        from the last position and time. Between calls the sphere moves on with its velocity
        (dead reckoning), so a ball driven at a lower rate than the physics step sweeps through
        particles instead of teleporting."""
        if self.scene.control_sphere is None:
            raise RuntimeError("this scene has no control_sphere")
        self.set_collider_pose("control_sphere", position, velocity=velocity,
                               angular_velocity=np.zeros(3))

    @property
    def ball_position(self) -> np.ndarray | None:
        """The control sphere's centre now (a copy), None without one."""
        return self.collider_pose("control_sphere")[0] if self.has_control_sphere else None

    @property
    def ball_velocity(self) -> np.ndarray | None:
        return self.collider_velocity("control_sphere")[0] if self.has_control_sphere else None

    # ---- colliders ----------------------------------------------------------------------------
    @property
    def collider_names(self) -> list[str]:
        return list(self.colliders.names)

    @property
    def collider_specs(self) -> tuple:
        """Each collider's shape and settings (scene_colliders.ColliderSpec), in index order."""
        return self.colliders.specs

    def set_collider_pose(self, name: str, position, orientation=None, velocity=None,
                          angular_velocity=None):
        """Pose kinematic collider ``name`` (world frame; orientation x y z w, None: keep).
        None velocities: from this pose and the last one set (time in between: simulation time).
        Between calls it moves on with its velocities. ValueError for a static collider or a bad
        value, KeyError for an unknown name."""
        self.colliders.set_pose(name, self.time, position, orientation, velocity, angular_velocity)

    def stop_collider(self, name: str):
        """Stop kinematic collider ``name`` where it is now (dead reckoning may have carried it
        past the accepted coordinates: stopped at their edge)."""
        p, q = self.collider_pose(name)
        self.set_collider_pose(name, np.clip(p, limits.COORDINATE.lo, limits.COORDINATE.hi), q,
                               np.zeros(3), np.zeros(3))

    def collider_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), orientation (4,) x y z w) of collider ``name`` now (copies)."""
        i = self.colliders.lookup(name)
        return self.colliders.x[i].copy(), self.colliders.q[i].copy()

    def collider_velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(linear (3,), angular (3,)) velocity of collider ``name``, world frame (copies)."""
        i = self.colliders.lookup(name)
        return self.colliders.v[i].copy(), self.colliders.w[i].copy()

    def collider_wrench(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(force (3,), torque (3,)) the particles and bodies exerted on collider ``name``, world
        frame, torque about the collider's origin, averaged over the simulation time since the
        last call for this collider (or since load / reset); with no time since (paused), the
        last average again."""
        return self.colliders.wrench(name, self.time)

    def set_material(self, restitution: float | None = None, friction: float | None = None):
        """Takes effect at the next step; friction 0 switches to the variant without friction."""
        self.configure(restitution=restitution, friction=friction)

    def set_gravity(self, gravity):
        self.configure(gravity=gravity)

    def _speed_substeps(self):
        """Substeps so that no two bodies close in by more than MAX_TRAVEL radii per substep:
        beyond that a fast pair can pass through each other between two contact checks, or
        bounce off the hard core too coarsely to keep its restitution."""
        collider = self.colliders.fastest_surface()
        v_rel = self._max_speed + max(self._max_speed, collider)
        # In floats until capped: an absurd speed must not overflow the integer conversion (a
        # runaway state is reported by the kernel's fault flag, not by an OverflowError here).
        need_f = v_rel * self._dt / (MAX_TRAVEL * self.r_min)
        need = math.ceil(need_f) if need_f <= MAX_SUBSTEPS else MAX_SUBSTEPS + 1
        n = max(self.base_substeps, min(max(need, 1), MAX_SUBSTEPS))
        if n != self.substeps:
            log.info("fastest closing speed %.3g m/s: %d substeps of dt (%s)", v_rel, n,
                     f"no pair closes in by more than {MAX_TRAVEL:g} radii per substep" if need <= MAX_SUBSTEPS
                     else f"capped at {MAX_SUBSTEPS}: contacts may be missed")
        self.substeps = n

    def step(self, n: int = 1):
        """Advance ``n`` steps of ``dt`` (each made of ``substeps`` kernel launches).

        The substep count is re-chosen at every call from the fastest particle of the previous
        call and the control sphere's speed (see _speed_substeps), and never below the stable one.
        Raises SimulationFault (naming the first bad step) once the state cannot be trusted; it
        keeps raising until ``reset``.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"step(n): n must be a whole number >= 0, got {n!r}")
        self._check_finite()
        self._speed_substeps()
        if self._cell_order is not None and self._reorder_due:
            self._reorder()
        self._travel.zero_()
        self.colliders.upload()
        var = self.variant()
        moving = self.colliders.moving
        n, done = int(n), 0
        if not (self._use_graphs and (var, moving) in self._loaded):
            # plain launches; with graphs only the first step of a variant (it loads the kernels)
            done = min(n, 1) if self._use_graphs else n
            for _ in range(done):
                self._one_step(var, moving)
            if done:
                self._loaded.add((var, moving))
        while done < n:
            chunk = min(GRAPH_STEPS, 1 << (n - done).bit_length() - 1)
            self._replay(var, moving, chunk)
            done += chunk
        for _ in range(n * self.substeps):
            self.time += self.dt_sub
        self.colliders.advance_host(n * self.substeps * self.dt_sub)
        self.steps += n
        self._state_version += 1
        self._read_status()
        self._check_finite()

    def _read_status(self):
        """Everything a step call reports back, in one copy from the device (one sync a call)."""
        dropped = getattr(self._grid, "dropped_arr", None)
        builds = self._neighbours.builds if self._neighbours is not None else self._dummy_i32
        wp.launch(make_status_kernel(self.precision), dim=1, device=self.device,
                  inputs=[self._bad, self._travel, dropped if dropped is not None else self._dummy_i32,
                          builds, self._status])
        step, i, kind, travel, drops, rebuilds = self._status.numpy()
        self._fault = (int(step), self._particle_id(int(i)) if step != INT_MAX else int(i), int(kind))
        if self._cell_order is not None and rebuilds - self._builds_at_reorder >= REORDER_AFTER_REBUILDS:
            self._reorder_due = True
            self._builds_at_reorder = rebuilds
        self._max_speed = float(travel) / self.dt_sub
        if dropped is not None:
            self._dropped = int(drops)

    def _reorder(self):
        """Put the loose particles' state (and their constants) in the grid's cell order."""
        self._cell_order.apply(self._neighbours.grid, self._a, self._b,
                               [self._radius, self._inv_mass, self._inv_inertia, self._inv_mass_t,
                                self._friction_of])
        wp.copy(self._b.clock, self._a.clock)  # the step count travels with the state
        self._a, self._b = self._b, self._a
        self._moved()  # the list holds slots: rebuild it
        self._reorder_due = False

    @property
    def storage_order(self) -> np.ndarray:
        """Which loose particle each storage slot holds (the state is kept in cell order with the
        neighbour list; every other answer of the World is in particle order)."""
        if self._cell_order is None or not self._cell_order.permuted:
            return np.arange(self.count)
        return self._cell_order.ids.numpy().astype(np.int64)

    def _in_particle_order(self, values: np.ndarray) -> np.ndarray:
        """Per-slot values of the loose particles (the first ``count``) in particle order."""
        slots = self._cell_order.slot_of_id if self._cell_order is not None else None
        return values if slots is None else values[slots]

    def _particle_id(self, i: int) -> int:
        """The particle in slot i (a body's sphere keeps its slot)."""
        if self._cell_order is None or not self._cell_order.permuted or i >= self.count:
            return int(i)
        return int(self._cell_order.ids.numpy()[i])

    def _one_step(self, var: Variant, moving: bool):
        """One step's launches: its substeps (the last one counts the step on the device)."""
        for k in range(self.substeps):
            self._substep(var, moving, last=k == self.substeps - 1)

    def _replay(self, var: Variant, moving: bool, steps: int):
        """``steps`` steps from a recorded graph: run plainly the first RECORD_AFTER times, then
        recorded (recording runs nothing) and launched. Everything a step reads that may change between
        calls (collider poses, the bounce tables, body states) lives in device arrays the graph
        reads; the kernels' scalar arguments are part of the key."""
        key = (var, moving, steps, self.substeps, id(self._a), self._scalars_key())
        graph = self._graphs.pop(key, None)
        if graph is None and self._runs.get(key, 0) < RECORD_AFTER:
            self._runs[key] = self._runs.get(key, 0) + 1
            if len(self._runs) > 16 * GRAPH_CACHE:
                self._runs.clear()
            for _ in range(steps):
                self._one_step(var, moving)
            return
        if graph is None:
            graph = self._record_and_launch(var, moving, steps)
        else:
            if steps * self.substeps % 2:
                self._a, self._b = self._b, self._a
            wp.capture_launch(graph)
        self._graphs[key] = graph
        while len(self._graphs) > GRAPH_CACHE:
            self._graphs.pop(next(iter(self._graphs)))

    def _record_and_launch(self, var: Variant, moving: bool, steps: int):
        """Record ``steps`` steps as a graph (recording runs nothing), then launch it (the first
        launch instantiates it)."""
        a, b = self._a, self._b
        try:
            with wp.ScopedCapture(device=self.device, force_module_load=False) as capture:
                for _ in range(steps):
                    self._one_step(var, moving)  # swaps the buffers as the replay will
            wp.capture_launch(capture.graph)
        except RuntimeError as exc:
            if self._neighbours is None or not self._neighbours.conditional:
                raise
            # a driver that cannot make the conditional rebuild node: record without it (the
            # failed launch ran nothing)
            self._neighbours.no_conditional(str(exc).splitlines()[0][:200])
            self._a, self._b = a, b
            return self._record_and_launch(var, moving, steps)
        return capture.graph

    @property
    def recorded_graphs(self) -> int:
        """How many recorded graphs of steps are kept for replay (0 with graphs off)."""
        return len(self._graphs)

    def _scalars_key(self) -> tuple:
        return (self.stiffness, self._zeta(), self.restitution, self.friction,
                tuple(self.gravity.tolist()), self.dt_sub, self.v_cap)

    def _substep(self, var: Variant, moving: bool = False, last: bool = True):
        dt = self.dt_sub
        if self._n_all:
            self._launch(var, self._a, self._b, dt, tick=int(last))
        if self.bodies is not None:
            self.bodies.integrate(self.gravity, dt, self._a.clock, self._bad, self._travel)
            self.bodies.place(self._b, self._inv_mass, self._inv_mass_t)
            if self._neighbours is not None:
                self._neighbours.flag_spheres(self._b.x, self.count, self._b.stale)
        self._a, self._b = self._b, self._a
        if moving:
            self.colliders.advance_device(dt)

    # Step-kernel arguments that can change between launches; the rest are fixed per buffer pair.
    _VARYING = ("k", "zeta", "e", "mu", "gravity", "dt", "v_cap", "v_rest", "tick")

    def _moved(self):
        """The host moved particles: the next step rebuilds the neighbour list."""
        self._a.stale.fill_(1)

    def _launch(self, var: Variant, src: _State, dst: _State, dt: float, cache: bool = True,
                tick: int = 0):
        if self._neighbours is not None:  # builds its own grid, only when the list is rebuilt
            self._neighbours.refresh(src.x, self._radius, src.stale, dst.stale, self._bod, cache=cache)
        elif self._grid is not None:
            self._grid.build(src.x)
        varying = self._varying_args(dt)
        varying["tick"] = int(tick)
        key = (var, id(src), id(dst))
        cmd = self._launches.get(key) if cache else None
        if cmd is None:
            args = self._fixed_args(src, dst)
            args.update(varying)
            kernel = make_step_kernel(var, self.launch.max_registers)
            names = [a.label for a in kernel.adj.args]
            cmd = wp.launch(kernel, dim=self._n_all, device=self.device,
                            inputs=[args[n] for n in names], record_cmd=True,
                            block_dim=self.launch.block_dim)
            cmd.index = {n: names.index(n) for n in self._VARYING}
            if cache:
                self._launches[key] = cmd
        else:  # replay the recorded launch: re-pack only what may have changed (cheaper)
            for name, value in varying.items():
                cmd.set_param_at_index(cmd.index[name], value)
        cmd.launch()

    def _varying_args(self, dt: float) -> dict:
        S, V = self.scalar, self.vec3
        # A resting contact's approach speed is what gravity adds in one step: no bounce from it.
        v_rest = 2.0 * float(np.linalg.norm(self.gravity)) * dt
        return {"k": S(self.stiffness), "zeta": S(self._zeta()), "e": S(self.restitution),
                "mu": S(self.friction), "gravity": V(*self.gravity), "dt": S(dt),
                "v_cap": S(self.v_cap), "v_rest": S(v_rest)}

    def _fixed_args(self, src: _State, dst: _State) -> dict:
        S = self.scalar
        structs = arg_structs(self.precision)
        return {
            "x": src.x, "v": src.v, "w": src.w, "q": src.q, "ncontact": src.ncontact,
            "bounce": self._bounce, "clock": src.clock, "clock_out": dst.clock,
            "radius": self._radius, "inv_mass": self._inv_mass, "inv_inertia": self._inv_inertia,
            "inv_mass_t": self._inv_mass_t,
            "planes": self._planes, "num_planes": len(self.scene.planes),
            "col": self.colliders.kernel_args(structs.colliders),
            "grid": wp.uint64(self._grid.id if isinstance(self._grid, SortedGrid) else 0),
            "r_max": S(self.r_max),
            "slots": self._slot_args(structs.slots),
            "x_out": dst.x, "v_out": dst.v, "w_out": dst.w, "q_out": dst.q,
            "ncontact_out": dst.ncontact, "penetration": self._penetration, "bad": self._bad,
            "travel": self._travel, "pairs": self._pairs, "pair_count": self._pair_count,
            "stale_out": dst.stale, "bod": self._bod,
            "nbr": (self._neighbours.kernel_args(structs.neighbours) if self._neighbours else fill(
                structs.neighbours, count=self._dummy_i32, items=self._dummy_i32, capacity=0,
                head=self._dummy_i32, next_of=self._dummy_i32, inv_cell=S(1.0), mask=0,
                x_built=self._dummy_vec3, half_skin=S(0.0))),
            "friction": self._friction_of,
        }

    def _slot_args(self, struct_type):
        g = self._grid if isinstance(self._grid, SlotsGrid) else None
        if g is None:
            return fill(struct_type, count=self._dummy_i32, items=self._dummy_i32,
                        lower=self.vec3(0.0, 0.0, 0.0), inv_cell=self.scalar(1.0),
                        dims=wp.vec3i(1, 1, 1), per_cell=1)
        return fill(struct_type, count=g.count, items=g.items, lower=g.lower_vec, inv_cell=g.inv_cell,
                    dims=g.dims_vec, per_cell=g.slots_per_cell)

    def _check_finite(self):
        step, i, kind = self._fault
        if step == INT_MAX:
            return
        what = "particle"
        if i < self.count:
            who = f"particle {i}, radius {self.radius[i]:g} m, mass {self.mass[i]:g} kg"
        else:  # a body names its first sphere
            what = "body"
            b = int(self.bodies.sphere_body[i - self.count])
            who = f"body {b}, {self.bodies.shapes[b].kind}, mass {self.bodies.mass[b]:g} kg"
        where = f"at step {step} ({who}); dt_sub={self.dt_sub:.3g} s, stiffness={self.stiffness:g}"
        if kind == FAULT_NON_FINITE:
            raise NonFiniteStateError(f"non-finite {what} state {where}")
        raise RunawayStateError(f"runaway {what} speed (> {limits.RUNAWAY_SPEED:g} m/s) {where}")

    def contact_pairs(self) -> set[tuple[int, int]]:
        """Every particle pair (i < j) the neighbour pass finds in contact now (test hook), as
        seen from i. With the sorted grid a pair seen from one side only is an error. Indices count the loose particles first, then the bodies' spheres (``body_spheres``)."""
        if not self._has_pairs:
            return set()
        if self._pairs.shape[0] < PAIR_CAPACITY:
            self._pairs = wp.zeros(PAIR_CAPACITY, dtype=wp.vec2i, device=self.device)
        self._pair_count.zero_()
        scratch = _State(self._n_all, self.precision, self.device)
        self._launch(self.variant(record_pairs=True), self._a, scratch, self.dt_sub, cache=False)
        self._a.stale.zero_()  # the list (if any) is now built for these positions
        if self.bodies is not None:
            self.bodies.clear_loads()
        k = int(self._pair_count.numpy()[0])
        if k > PAIR_CAPACITY:
            raise RuntimeError(f"{k} pairs exceed the test hook's capacity {PAIR_CAPACITY}")
        found = self._pairs.numpy()[:k].astype(np.int64)
        if self._cell_order is not None and self._cell_order.permuted:
            ids = np.concatenate([self._cell_order.ids.numpy(), np.arange(self.count, self._n_all)])
            found = ids[found]
        seen = {tuple(map(int, p)) for p in found}
        one_sided = sorted(p for p in seen if p[::-1] not in seen)
        if one_sided and not isinstance(self._grid, SlotsGrid):  # the slots grid drops by design
            raise RuntimeError(f"contacts seen from one side only (i sees j, j not i): {one_sided[:5]}")
        return {p for p in seen if p[0] < p[1]}

    def state(self) -> dict[str, np.ndarray]:
        """Copies of the loose particles' state as numpy arrays (world precision; mass and radius
        float64). Rigid bodies: ``body_state``."""
        n, order = self.count, self._in_particle_order
        return {
            "position": order(self._a.x.numpy()[:n]).copy(),
            "velocity": order(self._a.v.numpy()[:n]).copy(),
            "angular_velocity": order(self._a.w.numpy()[:n]).copy(),
            "orientation": order(self._a.q.numpy()[:n]).copy(),
            "radius": self.radius.copy(),
            "mass": self.mass.copy(),
        }

    def device_arrays(self) -> dict[str, wp.array]:
        """The current state of the loose particles as device arrays (views, no copy), for
        encoders that run on the device: ``position``, ``velocity``, ``orientation`` (xyzw) in the
        world's precision, ``radius``. Valid until the next ``step`` or ``reset`` (which swap the
        buffers): read them before stepping again. Kept in cell order, they are copied into
        particle order first (on the device)."""
        loose = self._loose
        arrays = (loose(self._a.x), loose(self._a.v), loose(self._a.q), loose(self._radius))
        if self._cell_order is not None and self._cell_order.permuted:
            # gathered once per state: the node's outputs each ask for them
            if self._gathered is None or self._gathered[0] != self._state_version:
                self._gathered = (self._state_version, self._cell_order.in_particle_order(*arrays))
            return dict(self._gathered[1])
        return dict(zip(("position", "velocity", "orientation", "radius"), arrays))

    def _loose(self, a: wp.array) -> wp.array:
        """The loose particles' part of a per-particle array (the bodies' spheres follow them)."""
        n = self.count
        if n == a.shape[0]:
            return a
        if n == 0:  # Warp refuses an empty slice
            return wp.empty(0, dtype=a.dtype, device=self.device)
        return a[:n]

    def positions(self) -> np.ndarray:
        return self._in_particle_order(self._a.x.numpy()[: self.count])

    def velocities(self) -> np.ndarray:
        return self._in_particle_order(self._a.v.numpy()[: self.count])

    def orientations(self) -> np.ndarray:
        return self._in_particle_order(self._a.q.numpy()[: self.count])

    # ---- rigid bodies -------------------------------------------------------------------------
    @property
    def body_count(self) -> int:
        return self.bodies.count if self.bodies is not None else 0

    def body_state(self) -> dict[str, np.ndarray]:
        """Copies of the bodies' state: ``position`` (B, 3) centre of mass, ``orientation``
        (B, 4) x y z w, ``velocity`` (B, 3), ``angular_velocity`` (B, 3) world frame (world
        precision), ``mass`` (B,) and ``inertia`` (B, 3, 3) about the centre of mass in the body
        frame (float64). Empty arrays when the scene has no bodies."""
        if self.bodies is None:
            z = lambda *shape: np.zeros(shape, dtype=self._np)  # noqa: E731
            return {"position": z(0, 3), "orientation": z(0, 4), "velocity": z(0, 3),
                    "angular_velocity": z(0, 3), "mass": np.zeros(0), "inertia": np.zeros((0, 3, 3))}
        return self.bodies.state()

    @property
    def body_shapes(self) -> tuple:
        """Each body's shape (scene_bodies.BodyShape: kind, params, spheres, mass, inertia)."""
        return self.bodies.shapes if self.bodies is not None else ()

    def body_device_arrays(self) -> dict[str, wp.array]:
        """The bodies' current ``position`` (centre of mass) and ``orientation`` (x y z w, the
        scene's body frame) as device arrays (no copy), for encoders that run on the device;
        empty dict without bodies. Valid until the next step."""
        if self.bodies is None:
            return {}
        return {"position": self.bodies.x, "orientation": self.bodies.q_scene}

    def body_spheres(self) -> dict[str, np.ndarray]:
        """Where the bodies' spheres are now: ``position`` (S, 3), ``radius`` (S,), ``body``
        (S,) index of the body each belongs to. In the order ``contact_pairs`` numbers them
        (after the loose particles)."""
        if self.bodies is None:
            return {"position": np.zeros((0, 3), dtype=self._np), "radius": np.zeros(0),
                    "body": np.zeros(0, dtype=np.int32)}
        return {"position": self._a.x.numpy()[self.count:].copy(),
                "radius": self.bodies.sphere_radius.copy(), "body": self.bodies.sphere_body.copy()}

    def _body_index(self, index) -> int:
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) \
                or not 0 <= index < self.body_count:
            raise IndexError(f"body index must be 0 .. {self.body_count - 1}, got {index!r}")
        return int(index)

    def set_body_pose(self, index: int, position, orientation=None):
        """Teleport body ``index`` (centre of mass, world frame; orientation x y z w, None:
        keep). Its velocities are kept. For tests and tools: a jump into other bodies or
        particles is pushed apart like any overlap."""
        b = self._body_index(index)
        p = api_values.vector(position, 3, "body position")
        for i, c in enumerate(p):
            limits.COORDINATE.check(float(c), f"body position[{i}]")
        q = None if orientation is None else api_values.unit_quaternion(orientation, "body orientation")
        self.bodies.set_state(b, position=p, orientation=q)
        self.bodies.place(self._a, self._inv_mass, self._inv_mass_t)
        self._moved()

    def set_body_velocity(self, index: int, velocity, angular_velocity=None):
        """Set body ``index``'s linear (and angular, world frame; None: keep) velocity."""
        b = self._body_index(index)
        v = api_values.vector(velocity, 3, "body velocity")
        limits.SPEED.check(float(np.linalg.norm(v)), "body speed")
        w = None
        if angular_velocity is not None:
            w = api_values.vector(angular_velocity, 3, "body angular velocity")
            limits.ANGULAR_SPEED.check(float(np.linalg.norm(w)), "body angular speed")
        self.bodies.set_state(b, velocity=v, angular_velocity=w)
        self.bodies.place(self._a, self._inv_mass, self._inv_mass_t)
        self._max_speed = max(self._max_speed, self.bodies.max_speed())

    def body_angular_momentum(self) -> np.ndarray:
        """(B, 3) each body's angular momentum about its centre of mass, world frame (float64)."""
        return self.bodies.angular_momentum() if self.bodies is not None else np.zeros((0, 3))

    def stats(self) -> dict:
        """Counts and energies; ``kinetic_energy`` and ``potential_energy`` cover particles and
        bodies (rotation included), ``body_kinetic_energy`` the bodies alone. The particle sums
        are reduced on the device (particle_sums.py): one small copy, whatever the count."""
        sums = self._sums.eval(self._a.x, self._a.v, self._a.w, self._inv_mass, self._inv_inertia,
                               self._a.ncontact, self._penetration, self.gravity, self.count,
                               self._n_all, int(COUNT_MASK))
        body_ke = body_pe = 0.0
        if self.bodies is not None:
            body_ke = sum(self.bodies.kinetic_energy())
            b = self.bodies.state()
            body_pe = float(-np.sum(b["mass"] * (b["position"].astype(np.float64) @ self.gravity)))
        return {
            "particles": self.count,
            "time": self.time,
            "steps": self.steps,
            "substeps": self.substeps,
            "dt_sub": self.dt_sub,
            "device": self.device,
            "dropped_particles": self._dropped,
            "neighbour_rebuilds": self._neighbours.rebuilds() if self._neighbours else None,
            "max_penetration": sums["max_penetration"],
            "contacts": sums["contacts"],
            "kinetic_energy": sums["kinetic_energy"] + body_ke,
            "potential_energy": sums["potential_energy"] + body_pe,
            "max_speed": sums["max_speed"],
            "bodies": self.body_count,
            "body_kinetic_energy": body_ke,
        }
