"""The rigid-body half of the World's public API (World inherits it): bodies' state, shapes,
spheres, and the teleport / velocity setters for tests and tools."""
from __future__ import annotations

import logging

import numpy as np
import warp as wp

from . import api_values, limits
from .body_overlaps import overlap_warnings

log = logging.getLogger("impetus_ros.physics")


class BodiesView:
    """Needs ``self.model`` (its ``bodies`` may be None), ``self.stepper`` and ``self.count``."""

    @property
    def body_count(self) -> int:
        return self.model.bodies.count if self.model.bodies is not None else 0

    def body_state(self) -> dict[str, np.ndarray]:
        """Copies of the bodies' state: ``position`` (B, 3) centre of mass, ``orientation``
        (B, 4) x y z w, ``velocity`` (B, 3), ``angular_velocity`` (B, 3) world frame (world
        precision), ``mass`` (B,) and ``inertia`` (B, 3, 3) about the centre of mass in the body
        frame (float64). Empty arrays when the scene has no bodies."""
        if self.model.bodies is None:
            def z(*shape):
                return np.zeros(shape, dtype=self.model.np_dtype)
            return {"position": z(0, 3), "orientation": z(0, 4), "velocity": z(0, 3),
                    "angular_velocity": z(0, 3), "mass": np.zeros(0), "inertia": np.zeros((0, 3, 3))}
        return self.model.bodies.state()

    @property
    def body_shapes(self) -> tuple:
        """Each body's shape (scene.body_shapes.BodyShape: kind, params, spheres, mass, inertia)."""
        return self.model.bodies.shapes if self.model.bodies is not None else ()

    def body_device_arrays(self) -> dict[str, wp.array]:
        """The bodies' current ``position`` (centre of mass) and ``orientation`` (x y z w, the
        scene's body frame) as device arrays (no copy), for encoders that run on the device;
        empty dict without bodies. Valid until the next step."""
        bodies = self.model.bodies
        if bodies is None:
            return {}
        return {"position": bodies.x, "orientation": bodies.q_scene}

    def body_spheres(self) -> dict[str, np.ndarray]:
        """Where the bodies' spheres are now: ``position`` (S, 3), ``radius`` (S,), ``body``
        (S,) index of the body each belongs to. In the order ``contact_pairs`` numbers them
        (after the loose particles)."""
        bodies = self.model.bodies
        if bodies is None:
            return {"position": np.zeros((0, 3), dtype=self.model.np_dtype), "radius": np.zeros(0),
                    "body": np.zeros(0, dtype=np.int32)}
        return {"position": self.stepper.a.x.numpy()[self.count:].copy(),
                "radius": bodies.sphere_radius.copy(), "body": bodies.sphere_body.copy()}

    def body_angular_momentum(self) -> np.ndarray:
        """(B, 3) each body's angular momentum about its centre of mass, world frame (float64)."""
        bodies = self.model.bodies
        return bodies.angular_momentum() if bodies is not None else np.zeros((0, 3))

    def body_energies(self) -> tuple[float, float]:
        """(kinetic, potential) energy of all bodies together, in J (0, 0 without bodies)."""
        bodies = self.model.bodies
        if bodies is None:
            return 0.0, 0.0
        b = bodies.state()
        pe = float(-np.sum(b["mass"] * (b["position"].astype(np.float64) @ self.gravity)))
        return sum(bodies.kinetic_energy()), pe

    def max_body_speed(self) -> float:
        """The fastest centre of mass of a body now, m/s (0 without bodies)."""
        v = self.body_state()["velocity"].astype(np.float64)
        return float(np.linalg.norm(v, axis=1).max()) if len(v) else 0.0

    def warn_initial_overlaps(self):
        """Log one line for each body that starts overlapping something (after a reset)."""
        for line in overlap_warnings(self.model, self.stepper.a, self.settings.v_cap):
            log.warning(line)

    def _body_index(self, index) -> int:
        if self.body_count == 0:
            raise IndexError(f"this scene has no rigid bodies (body index {index!r})")
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) \
                or not 0 <= index < self.body_count:
            raise IndexError(f"body index must be 0 .. {self.body_count - 1}, got {index!r}")
        return int(index)

    def _place_bodies(self):
        c = self.model.constants
        self.model.bodies.place(self.stepper.a, c.inv_mass, c.inv_mass_t)

    def set_body_pose(self, index: int, position, orientation=None):
        """Teleport body ``index`` (centre of mass, world frame; orientation x y z w, None:
        keep). Its velocities are kept. For tests and tools: a jump into other bodies or
        particles is pushed apart like any overlap."""
        self.stepper.settle()
        b = self._body_index(index)
        p = api_values.vector(position, 3, "body position")
        for i, c in enumerate(p):
            limits.COORDINATE.check(float(c), f"body position[{i}]")
        q = None if orientation is None else api_values.unit_quaternion(orientation, "body orientation")
        self.model.bodies.set_state(b, position=p, orientation=q)
        self._place_bodies()
        self.stepper.a.stale.fill_(1)  # the host moved particles: rebuild the neighbour list
        self._state_version += 1  # what caches the state (the sensors' sphere grid) is stale

    def set_body_velocity(self, index: int, velocity, angular_velocity=None):
        """Set body ``index``'s linear (and angular, world frame; None: keep) velocity."""
        self.stepper.settle()  # the fastest speed it raises must not be overwritten by a pending call's
        b = self._body_index(index)
        v = api_values.vector(velocity, 3, "body velocity")
        limits.SPEED.check(float(np.linalg.norm(v)), "body speed")
        w = None
        if angular_velocity is not None:
            w = api_values.vector(angular_velocity, 3, "body angular velocity")
            limits.ANGULAR_SPEED.check(float(np.linalg.norm(w)), "body angular speed")
        bodies = self.model.bodies
        bodies.set_state(b, velocity=v, angular_velocity=w)
        self._place_bodies()
        self.stepper.max_speed = max(self.stepper.max_speed, bodies.max_speed())
