"""The rigid bodies of a world on the device: their model (mass, principal moments, sphere
offsets), their state (one buffer: each body is read and written by its own thread only), and
the two passes that move them (see body_kernels).

A body's spheres are particles of the world's particle arrays, after the loose particles
(indices ``first`` .. ``first + sphere_count``). A contact of a body sphere is damped and
limited for the body's mass shared among the spheres that touched something last step
(M / K_c, written by ``place``); the stable step is chosen for the smallest share, M / K, when
all K spheres touch. A body of one sphere is exactly a loose particle.

Inside, a body is kept in its principal frame: ``orientation`` here is the scene's orientation
times the rotation from the principal axes to the scene's body axes. ``state()`` and the
setters speak the scene's body frame.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from . import quaternions as quat
from .body_kernels import make_body_kernels
from .kernel_args import fill
from .kernel_args import scalar_type

# Moments within this relative spread are one moment: the body turns exactly about omega.
ISOTROPIC_SPREAD = 1.0e-9


def principal_frame(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(moments (3,), P (3, 3) proper rotation whose columns are the principal axes in the body
    frame), so inertia = P diag(moments) P^T."""
    inertia = 0.5 * (inertia + inertia.T)
    moments, axes = np.linalg.eigh(inertia)
    if moments.max() - moments.min() <= ISOTROPIC_SPREAD * moments.max():
        return np.full(3, moments.mean()), np.eye(3)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    return moments, axes


class RigidBodies:
    def __init__(self, bodies, first: int, precision: str, device: str, v_cap: float):
        self.count = b = bodies.count
        self.v_cap = v_cap  # a released body's fastest point is held to it (body_kernels)
        self.first = first
        self.shapes = bodies.shapes
        scalar = scalar_type(precision)
        vec3 = wp.types.vector(3, scalar)
        self._vec3, self._quat = vec3, wp.types.quaternion(scalar)
        self._np = np.float64 if precision == "float64" else np.float32
        self.device = device

        self.mass = np.array([s.mass for s in bodies.shapes], dtype=np.float64)
        self.inertia = np.stack([s.inertia for s in bodies.shapes]).astype(np.float64)  # body frame
        frames = {}  # copies of one item share one shape: decompose it once
        for s in bodies.shapes:
            if id(s) not in frames:
                frames[id(s)] = principal_frame(s.inertia)
        self._moments = np.stack([frames[id(s)][0] for s in bodies.shapes])
        axes = [frames[id(s)][1] for s in bodies.shapes]
        self._q_axes = np.stack([quat.from_matrix(p) for p in axes])  # principal -> body frame

        counts = np.array([len(s.sphere_radii) for s in bodies.shapes], dtype=np.int64)
        self.sphere_count = int(counts.sum())
        self.sphere_start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.sphere_body = np.repeat(np.arange(b), counts).astype(np.int32)
        self.sphere_radius = np.concatenate([s.sphere_radii for s in bodies.shapes]).astype(np.float64)
        offsets = np.concatenate([s.sphere_offsets @ p for s, p in zip(bodies.shapes, axes)])  # P^T off
        self.sphere_mass = (self.mass / counts)[self.sphere_body]
        reach = np.array([np.linalg.norm(s.sphere_offsets, axis=1).max() for s in bodies.shapes])
        # a sphere's own turn in friction's stick limit: r^2 over the body's smallest moment
        # (for a one-sphere body 2.5 / M, exactly a loose particle's)
        spin = self.sphere_radius ** 2 / self._moments.min(axis=1)[self.sphere_body]

        dt = self._np
        arr = lambda a, t: wp.array(np.ascontiguousarray(a, dtype=dt), dtype=t, device=device)  # noqa: E731
        self._inv_mass = arr(1.0 / self.mass, scalar)
        self._moments_d = arr(self._moments, vec3)
        iso = (self._moments.max(axis=1) - self._moments.min(axis=1)) <= ISOTROPIC_SPREAD * self._moments.max(axis=1)
        self._isotropic = wp.array(iso.astype(np.int32), dtype=wp.int32, device=device)
        self._reach = arr(reach, scalar)
        self._first_sphere = wp.array((first + self.sphere_start).astype(np.int32), dtype=wp.int32, device=device)
        self.sphere_body_d = wp.array(self.sphere_body, dtype=wp.int32, device=device)
        self._offset = arr(offsets, vec3)
        self._spin = arr(spin, scalar)
        self.x = wp.zeros(b, dtype=vec3, device=device)
        self.q = wp.zeros(b, dtype=self._quat, device=device)
        self.v = wp.zeros(b, dtype=vec3, device=device)
        self.w = wp.zeros(b, dtype=vec3, device=device)  # follows from momentum and q
        self.momentum = wp.zeros(b, dtype=vec3, device=device)  # angular, world frame
        self._touching_now = wp.zeros(b, dtype=wp.int32, device=device)
        self._touching = wp.zeros(b, dtype=wp.int32, device=device)
        self._axes_inv = arr(quat.conjugate(self._q_axes), self._quat)
        self.q_scene = wp.zeros(b, dtype=self._quat, device=device)  # orientation in the scene's frame
        self.force = wp.zeros(b, dtype=vec3, device=device)
        self.torque = wp.zeros(b, dtype=vec3, device=device)
        self._initial = bodies
        self._integrate, self._place = make_body_kernels(precision)

    # ---- passes -------------------------------------------------------------------------------
    def integrate(self, gravity, dt: float, clock: wp.array, bad: wp.array, travel: wp.array):
        S = scalar_type("float64" if self._np is np.float64 else "float32")
        wp.launch(self._integrate, dim=self.count, device=self.device, inputs=[
            self.x, self.q, self.v, self.w, self.momentum, self._inv_mass, self._moments_d,
            self._isotropic, self._reach, self._first_sphere, self.force, self.torque,
            self._touching_now, self._touching, self._axes_inv, self.q_scene, self._vec3(*gravity),
            S(dt), S(self.v_cap), clock, bad, travel])

    def place(self, state, inv_mass: wp.array, inv_mass_t: wp.array):
        """Write the spheres' positions and velocities into a state buffer (its x, v, w, q), and
        their contact masses into the world's ``inv_mass`` and ``inv_mass_t``."""
        wp.launch(self._place, dim=self.sphere_count, device=self.device, inputs=[
            self.x, self.q, self.v, self.w, self.sphere_body_d, self._offset, self.first,
            self._inv_mass, self._touching, self._spin, state.x, state.v, state.w, state.q,
            inv_mass, inv_mass_t])

    def kernel_args(self, struct_type):
        """The step kernel's BodyArgs (kernel_args.py): which body each sphere is of, where the
        bodies' centres are (the torque arm) and where to gather their forces and contacts."""
        return fill(struct_type, first_sphere=self.first, sphere_body=self.sphere_body_d, x=self.x,
                    force=self.force, torque=self.torque, touching=self._touching_now)

    def clear_loads(self):
        """Forget gathered forces and contacts (after a dry run of the step kernel)."""
        self.force.zero_()
        self.torque.zero_()
        self._touching_now.zero_()

    # ---- state --------------------------------------------------------------------------------
    def reset(self):
        s = self._initial
        self._write(s.position, s.orientation, s.velocity, s.angular_velocity)

    def _write(self, position, orientation, velocity, angular_velocity):
        dt = self._np
        q = quat.multiply(orientation, self._q_axes)
        w = np.asarray(angular_velocity, dtype=np.float64)
        self.x.assign(np.asarray(position, dtype=dt))
        self.q.assign(q.astype(dt))
        self.q_scene.assign(np.asarray(orientation, dtype=dt))
        self.v.assign(np.asarray(velocity, dtype=dt))
        self.w.assign(w.astype(dt))
        self.momentum.assign(quat.rotate(q, self._moments * quat.rotate(quat.conjugate(q), w)).astype(dt))

    def device_state(self) -> dict[str, wp.array]:
        """Every device array of the bodies that changes as they step (a saved world holds them)."""
        return {"x": self.x, "q": self.q, "v": self.v, "w": self.w, "momentum": self.momentum,
                "q_scene": self.q_scene, "force": self.force, "torque": self.torque,
                "_touching": self._touching, "_touching_now": self._touching_now}

    def state(self) -> dict[str, np.ndarray]:
        return {"position": self.x.numpy().copy(), "orientation": self.q_scene.numpy().copy(),
                "velocity": self.v.numpy().copy(), "angular_velocity": self.w.numpy().copy(),
                "mass": self.mass.copy(), "inertia": self.inertia.copy()}

    def set_state(self, index: int, position=None, orientation=None, velocity=None,
                  angular_velocity=None):
        """Replace some of one body's state (None: keep)."""
        s = self.state()
        for key, value in (("position", position), ("orientation", orientation),
                           ("velocity", velocity), ("angular_velocity", angular_velocity)):
            if value is not None:
                s[key] = s[key].astype(np.float64)
                s[key][index] = value
        self._write(s["position"], s["orientation"], s["velocity"], s["angular_velocity"])

    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy of all bodies."""
        if not self.count:
            return 0.0, 0.0
        v = self.v.numpy().astype(np.float64)
        lb = quat.rotate(quat.conjugate(self.q.numpy()), self.momentum.numpy().astype(np.float64))
        return (float(0.5 * np.sum(self.mass * np.sum(v * v, axis=1))),
                float(0.5 * np.sum(lb ** 2 / self._moments)))

    def angular_momentum(self) -> np.ndarray:
        """(B, 3) angular momentum about each body's centre of mass, world frame."""
        return self.momentum.numpy().astype(np.float64)

    def max_speed(self) -> float:
        """Fastest sphere centre now (|v| + |w| reach), for the first step's substeps."""
        if not self.count:
            return 0.0
        reach = self._reach.numpy().astype(np.float64)
        return float(np.max(np.linalg.norm(self.v.numpy(), axis=1)
                            + np.linalg.norm(self.w.numpy(), axis=1) * reach))
