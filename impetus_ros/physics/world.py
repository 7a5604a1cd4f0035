"""The particle world: the public face over a scene's Model, its two State buffers, the Solver
that steps one into the other and the Stepper that runs step calls (substeps, recorded graphs,
faults). Everything it answers is in particle order and in SI units."""
from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import warp as wp

from impetus_ros.warp_setup import init_warp

from . import limits, snapshot
from .faults import NonFiniteStateError, RunawayStateError, SimulationFault, raise_fault
from .model import build_model, resolve_device
from .particle_sums import ParticleSums
from .scene import Scene, SceneError, load_scene
from .settings import Settings
from .solver import Solver
from .state import leading
from .kernels.flags import COUNT_MASK
from .step_call import StepCall
from .stepper import LaunchSettings, Stepper
from .world_bodies import BodiesView
from .world_sensors import SensorsView

__all__ = ["World", "LaunchSettings", "StepCall", "SimulationFault", "NonFiniteStateError",
           "RunawayStateError", "resolve_device"]

class World(BodiesView, SensorsView):
    def __init__(self, scene: Scene, device: str | None = None,
                 launch: LaunchSettings | None = None):
        init_warp(library=True)  # quiet unless IMPETUS_VERBOSE=1 (a program's own Warp settings kept)
        self.launch = launch or LaunchSettings()
        bed = None  # world.initial_state: the saved world the particles and bodies come from
        if scene.initial_state is not None:
            scene, bed = snapshot.bed_scene(scene)
        self.scene = scene
        self.device = resolve_device(device or scene.device)
        self.model = model = build_model(scene, self.device)
        self.precision, self.count = model.precision, model.count
        self.mass, self.radius, self.bodies, self.colliders = model.mass, model.radius, model.bodies, model.colliders
        self.r_max, self.r_min = model.r_max, model.r_min
        self.settings = Settings(scene, model.colliders, model.np_dtype, self.device)
        self.solver = Solver(model, self.settings, self.launch)
        self.stepper = Stepper(model, self.settings, self.solver, self.launch)
        self._sums = ParticleSums(self.device)
        self._state_version = 0  # counts the changes of the state (steps, resets)
        self._gathered = None  # (state version, device_arrays in particle order)
        self._snapshot = None  # (entries, path, whole) of the saved world this one starts from
        model.warn_hopeless(self.settings.stiffness, self.settings.gravity)
        if bed is not None:
            self._snapshot = (bed, str(scene.initial_state), False)
        with snapshot.refusals(scene.initial_state, bed=True) if bed is not None else contextlib.nullcontext():
            self.reset()
        self.warn_initial_overlaps()

    @classmethod
    def from_scene(cls, source: str | Path | dict | Scene, device: str | None = None,
                   launch: LaunchSettings | None = None, **world_overrides) -> "World":
        scene = source if isinstance(source, Scene) else load_scene(source, **world_overrides)
        return cls(scene, device=device, launch=launch)

    @classmethod
    def from_state(cls, path: str | Path, device: str | None = None,
                   launch: LaunchSettings | None = None) -> "World":
        """The world saved by ``save_state`` in ``path``, on ``device`` (None: the one it was
        saved on, or the CPU where this machine has no CUDA); it continues bit for bit on the same
        device and precision, and ``reset`` returns to it. snapshot.SnapshotError says why a file
        is refused."""
        data = snapshot.read(path)
        with snapshot.refusals(path, bed=False):
            scene = snapshot.scene_of(data, path)
            world = cls(scene, device=device or snapshot.saved_device(data), launch=launch)
            world._snapshot = (data, str(path), True)
            snapshot.apply(world, data, path)
        world._state_version += 1
        return world

    def save_state(self, path: str | Path) -> Path:
        """Write everything needed to continue (snapshot.py) to ``path``; its absolute path.
        OSError (naming the path) where it cannot be written, ValueError for a faulted world."""
        self.stepper.settle()  # a pending call's fault refuses the save like any other
        return snapshot.save(self, path)

    @property
    def started_from(self) -> str | None:
        """The saved world this one started from (from_state, or world.initial_state), or None."""
        return None if self._snapshot is None else self._snapshot[1]

    # ---- settings -----------------------------------------------------------------------------
    dt = property(lambda self: self.settings.dt)
    dt_sub = property(lambda self: self.stepper.dt_sub)
    substeps = property(lambda self: self.stepper.substeps)
    base_substeps = property(lambda self: self.stepper.base_substeps)
    restitution = property(lambda self: self.settings.restitution)
    friction = property(lambda self: self.settings.friction)
    gravity = property(lambda self: self.settings.gravity)
    stiffness = property(lambda self: self.settings.stiffness)
    v_cap = property(lambda self: self.settings.v_cap)

    def stable_dt(self, restitution: float | None = None) -> float:
        """Stable step of the stiffest contact (dem), at the world's restitution or the one given
        (the damping it implies lowers the limit); infinite for the impulse solver."""
        return self.stepper.stable_dt(restitution)

    def configure(self, *, dt: float | None = None, restitution: float | None = None,
                  friction: float | None = None, gravity=None, dry_run: bool = False):
        """Change several settings at once, checked together as they will be (a new restitution
        changes the damping and so the stable step a new dt is checked against). Raises
        ValueError with the reason and changes nothing if any is refused; ``dry_run`` only checks.
        Takes effect at the next step."""
        self.stepper.settle()  # a pending call's status is read in the settings it ran with
        new_dt, e, mu, g = Settings.checked(dt, restitution, friction, gravity, self.settings)
        try:
            substeps = self.stepper.choose_substeps(self.scene.substeps, new_dt, e, quiet=dry_run)
        except SceneError as exc:
            why = str(exc).removeprefix("world.dt: ")
            if restitution is not None and e != self.settings.restitution:
                why = f"with restitution {e:g} (it sets the damping): {why}"
            raise ValueError(why) from None
        if dry_run:
            return
        self.settings.update(new_dt, e, mu, g)
        self.stepper.base_substeps = substeps
        self.stepper.speed_substeps()

    def set_dt(self, dt: float):
        """New physics step; substeps follow the scene's rule (auto, or refused past the limit)."""
        self.configure(dt=dt)

    def set_material(self, restitution: float | None = None, friction: float | None = None):
        """Takes effect at the next step; friction 0 switches to the variant without friction."""
        self.configure(restitution=restitution, friction=friction)

    def set_gravity(self, gravity):
        self.configure(gravity=gravity)

    def variant(self, record_pairs: bool = False):
        return self.solver.variant(record_pairs)

    @property
    def stages(self) -> list[str]:
        """Names of the passes one step runs, in order."""
        return self.solver.stages

    @property
    def recorded_graphs(self) -> int:
        """How many recorded graphs of steps are kept for replay (0 with graphs off)."""
        return self.stepper.recorded_graphs

    @property
    def planes(self) -> np.ndarray:
        """(P, 4) unit normal and offset of each plane n.x + offset = 0 (a copy)."""
        return self.scene.planes.copy()

    # ---- stepping -----------------------------------------------------------------------------
    def reset(self):
        """Back to the scene's initial state (a loaded world: the saved one); ``time`` restarts
        at 0 (a loaded world: the saved time)."""
        self._state_version += 1
        self.steps, self.time = 0, 0.0
        self.stepper.reset()
        if self._snapshot is not None:  # loaded from a saved world: back to it, history and all
            snapshot.apply(self, *self._snapshot)

    def step(self, n: int = 1, wait: bool = True) -> "StepCall":
        """Advance ``n`` steps of ``dt`` (each made of ``substeps`` kernel launches).

        The substep count is re-chosen at every call from the fastest particle of the previous
        call and the kinematic colliders' speed (Stepper.speed_substeps), and never below the
        stable one. Raises SimulationFault (naming the first bad step) once the state cannot be
        trusted; it keeps raising until ``reset``.

        ``wait`` False returns once the steps are launched, so the host's next work (a control
        loop's reads, the next pose) overlaps the device's. The call's outcome (its faults, the
        colliders' wrench sums, the fastest particle the next substep count comes from) is read
        when asked for: the returned StepCall's ``wait`` or ``collider_wrench``, or any World
        call that needs it (``collider_wrench``, ``stats``, a settings change, a save). Poses set
        meanwhile take effect at the next step call, as always.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"step(n): n must be a whole number >= 0, got {n!r}")
        st = self.stepper
        st.settle_before_launch()
        self._check_finite()
        st.speed_substeps()
        number = st.run(int(n), wait=bool(wait))
        for _ in range(int(n) * self.substeps):
            self.time += self.dt_sub
        self.colliders.advance_host(int(n) * self.substeps * self.dt_sub)
        self.steps += int(n)
        self._state_version += 1
        if wait:
            self._check_finite()
        return StepCall(self, number, self.time, st.epoch)

    def settle(self):
        """Read the outcome of every step call launched with ``wait=False`` (waits for the
        device); raises SimulationFault as ``step`` would have."""
        self.stepper.settle()
        self._check_finite()

    def _check_finite(self):
        raise_fault(self.model, self.stepper.fault, self.dt_sub, self.settings.stiffness)

    def contact_pairs(self) -> set[tuple[int, int]]:
        """Every particle pair (i < j) the neighbour pass finds in contact now (test hook), as
        seen from i. With the sorted grid a pair seen from one side only is an error. Indices
        count the loose particles first, then the bodies' spheres (``body_spheres``)."""
        return self.solver.contact_pairs(self.stepper.a, self.dt_sub)

    def open_contacts(self) -> dict:
        """The contacts that keep a tangential spring now (dem), see Solver.open_contacts."""
        return self.solver.open_contacts()

    # ---- the loose particles ------------------------------------------------------------------
    @property
    def storage_order(self) -> np.ndarray:
        """Which loose particle each storage slot holds (the state is kept in cell order with the
        neighbour list; every other answer of the World is in particle order)."""
        ids = self.solver.slot_ids()
        return np.arange(self.count) if ids is None else ids.astype(np.int64)

    def _in_particle_order(self, values: np.ndarray) -> np.ndarray:
        """Per-slot values of the loose particles (the first ``count``) in particle order."""
        order = self.solver.cell_order
        slots = order.slot_of_id if order is not None else None  # None: not permuted
        return values if slots is None else values[slots]

    def state(self) -> dict[str, np.ndarray]:
        """Copies of the loose particles' state as numpy arrays (world precision; mass and radius
        float64). Rigid bodies: ``body_state``."""
        a, n, order = self.stepper.a, self.count, self._in_particle_order
        return {
            "position": order(a.x.numpy()[:n]).copy(),
            "velocity": order(a.v.numpy()[:n]).copy(),
            "angular_velocity": order(a.w.numpy()[:n]).copy(),
            "orientation": order(a.q.numpy()[:n]).copy(),
            "radius": self.radius.copy(),
            "mass": self.mass.copy(),
        }

    def device_arrays(self) -> dict[str, wp.array]:
        """The current state of the loose particles as device arrays (views, no copy), for
        encoders that run on the device: ``position``, ``velocity``, ``orientation`` (xyzw) in the
        world's precision, ``radius``. Valid until the next ``step`` or ``reset`` (which swap the
        buffers): read them before stepping again. Kept in cell order, they are copied into
        particle order first (on the device)."""
        a, n, order = self.stepper.a, self.count, self.solver.cell_order
        arrays = tuple(leading(x, n) for x in (a.x, a.v, a.q, self.model.constants.radius))
        if order is not None and order.permuted:
            # gathered once per state: the node's outputs each ask for them
            if self._gathered is None or self._gathered[0] != self._state_version:
                self._gathered = (self._state_version, order.in_particle_order(*arrays))
            return dict(self._gathered[1])
        return dict(zip(("position", "velocity", "orientation", "radius"), arrays))

    @property
    def state_version(self) -> int:
        """Changes whenever the state does (a step, a reset): a cache of it is current while equal."""
        return self._state_version

    @property
    def sphere_slots(self) -> int:
        """Every sphere the step moves: the loose particles, then the bodies' spheres."""
        return self.model.n_all

    def sphere_arrays(self) -> tuple[wp.array, wp.array]:
        """(position, radius) of every sphere (sphere_slots) as device arrays in storage order (the
        cell order's, not the particles'), world precision; views valid until the next step."""
        n = self.model.n_all
        return leading(self.stepper.a.x, n), leading(self.model.constants.radius, n)

    def particle_materials(self) -> np.ndarray:
        """Each loose particle's material: 0 the default, i + 1 scene.materials[i]."""
        c = self.model.constants
        if not c.per_particle_material:
            return np.zeros(self.count, dtype=np.int32)
        return self._in_particle_order(c.material.numpy()[: self.count]).copy()

    def positions(self) -> np.ndarray:
        return self._in_particle_order(self.stepper.a.x.numpy()[: self.count])

    def velocities(self) -> np.ndarray:
        return self._in_particle_order(self.stepper.a.v.numpy()[: self.count])

    def orientations(self) -> np.ndarray:
        return self._in_particle_order(self.stepper.a.q.numpy()[: self.count])

    def stats(self) -> dict:
        """Counts, energies and speeds; ``kinetic_energy`` and ``potential_energy`` cover
        particles and bodies (rotation included), ``body_kinetic_energy`` the bodies alone.
        ``max_speed`` is the fastest of the loose particles and the bodies' spheres (a sphere
        moves with its body's v + w x r: the fastest point of a body that can touch anything);
        ``max_body_speed`` the fastest centre of mass of a body (0 without bodies). The particle
        sums are reduced on the device (particle_sums.py): one small copy, whatever the count."""
        self.stepper.settle()
        a, c, model = self.stepper.a, self.model.constants, self.model
        sums = self._sums.eval(a.x, a.v, a.w, c.inv_mass, c.inv_inertia, a.ncontact,
                               self.solver.penetration, self.gravity, self.count, model.n_all,
                               int(COUNT_MASK))
        body_ke, body_pe = self.body_energies()
        neighbours = self.solver.neighbours
        return {
            "particles": self.count,
            "time": self.time,
            "steps": self.steps,
            "substeps": self.substeps,
            "dt_sub": self.dt_sub,
            "device": self.device,
            "dropped_particles": self.stepper.dropped,
            "history_overflow": self.solver.history.overflowed(),  # contact-steps without a spring
            "neighbour_rebuilds": neighbours.rebuilds() if neighbours else None,
            "max_penetration": sums["max_penetration"],
            "contacts": sums["contacts"],
            "kinetic_energy": sums["kinetic_energy"] + body_ke,
            "potential_energy": sums["potential_energy"] + body_pe,
            "max_speed": sums["max_speed"],
            "max_body_speed": self.max_body_speed(),
            "bodies": self.body_count,
            "body_kinetic_energy": body_ke,
        }

    # ---- kinematic colliders (the control sphere is the one named control_sphere) ------------
    @property
    def collider_names(self) -> list[str]:
        return list(self.colliders.names)

    @property
    def collider_specs(self) -> tuple:
        """Each collider's shape and settings (scene.colliders.ColliderSpec), in index order."""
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
        last average again. Reads the outcome of step calls still pending (``step(wait=False)``)."""
        self.stepper.settle()
        return self.colliders.wrench(name, self.time)

    # The scene's control_sphere: key makes the ball (a collider named control_sphere); a
    # collider the file's colliders: list names so is not one.
    @property
    def has_control_sphere(self) -> bool:
        return self.scene.control_sphere is not None

    @property
    def control_sphere_radius(self) -> float | None:
        return self.scene.control_sphere["radius"] if self.has_control_sphere else None

    def set_control_sphere(self, position, velocity=None):
        """Move the kinematic collider ``control_sphere``. ``velocity`` None: from the last
        position and time. Between calls the sphere moves on with its velocity (dead reckoning),
        so a ball driven at a lower rate than the physics step sweeps through particles instead
        of teleporting."""
        if not self.has_control_sphere:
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
