"""Colliders: shaped bodies the particles collide with but that do not move in response.

A ``static`` collider stays where the scene put it; a ``kinematic`` one is posed from outside
(``set_pose``) and moves on with its linear and angular velocity between two poses (dead
reckoning), so a collider driven at a lower rate than the physics sweeps through the grains
instead of teleporting. Shapes are queried in the collider's own frame (analytic distances, or
a wp.Mesh built once), so moving a mesh needs no refit.

State lives twice: on the host in float64 (the truth: poses, velocities, set times) and on the
device for the kernels. The device copy is written once per World.step call and advanced by
``advance_colliders`` every substep, the same motion the host applies in closed form at the end of
the call; the next call writes the host's exact pose again, so float32 rounding never accumulates.

What the particles push each collider with is summed on the device as an impulse and its moment
about the collider's origin (float64, spread over WRENCH_LANES lanes); ``wrench`` turns the
sums since the last call into the average force and torque over that time.
"""

import math

import numpy as np
import warp as wp

from . import api_values, limits
from . import quaternions as quat
from .kernel_args import WRENCH_LANES, fill, scalar_type
from .kernels.shapes import COLLIDER_KINDS, bound_and_size, world_extent


def rotation(axis_angle: np.ndarray) -> np.ndarray:
    """The unit quaternion (x y z w) of a rotation vector (axis * angle)."""
    angle = float(np.linalg.norm(axis_angle))
    if angle < 1e-300:
        return np.array([0.0, 0.0, 0.0, 1.0])
    return np.concatenate([axis_angle / angle * math.sin(0.5 * angle), [math.cos(0.5 * angle)]])


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """Axis * angle (angle in [0, pi]) of a unit quaternion."""
    q = q if q[3] >= 0 else -q
    s = float(np.linalg.norm(q[:3]))
    if s < 1e-15:
        return 2.0 * q[:3]  # small angle
    return q[:3] / s * 2.0 * math.atan2(s, q[3])


def _make_pose_kernels(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    quat_t = wp.types.quaternion(scalar)

    @wp.kernel(module="unique")
    def advance_colliders(x: wp.array(dtype=vec3), q: wp.array(dtype=quat_t), v: wp.array(dtype=vec3),
                w: wp.array(dtype=vec3), dt: scalar, kind: wp.array(dtype=wp.int32),
                size: wp.array(dtype=vec3), bound: wp.array(dtype=scalar), extent: wp.array(dtype=vec3)):
        """One substep of dead reckoning: x += v dt, q turned by w dt (exact for constant w); then
        the world box that holds the posed shape."""
        c = wp.tid()
        x[c] = x[c] + v[c] * dt
        wc = w[c]
        speed = wp.length(wc)
        qc = q[c]
        if speed * dt > scalar(1.0e-15):
            half = scalar(0.5) * speed * dt
            axis = wc * (wp.sin(half) / speed)
            qc = wp.normalize(quat_t(axis[0], axis[1], axis[2], wp.cos(half)) * qc)
            q[c] = qc
        extent[c] = world_extent(kind[c], size[c], bound[c], qc)

    @wp.kernel(module="unique")
    def place_colliders(poses: wp.array2d(dtype=scalar), x: wp.array(dtype=vec3), q: wp.array(dtype=quat_t),
                        v: wp.array(dtype=vec3), w: wp.array(dtype=vec3), kind: wp.array(dtype=wp.int32),
                        size: wp.array(dtype=vec3), bound: wp.array(dtype=scalar), extent: wp.array(dtype=vec3)):
        """The host's poses and velocities (one row a collider: x, q, v, w; one copy for them
        all), and the world box that holds each posed shape."""
        c = wp.tid()
        x[c] = vec3(poses[c, 0], poses[c, 1], poses[c, 2])
        qc = quat_t(poses[c, 3], poses[c, 4], poses[c, 5], poses[c, 6])
        q[c] = qc
        v[c] = vec3(poses[c, 7], poses[c, 8], poses[c, 9])
        w[c] = vec3(poses[c, 10], poses[c, 11], poses[c, 12])
        extent[c] = world_extent(kind[c], size[c], bound[c], qc)

    return advance_colliders, place_colliders


_POSE_KERNELS = {}


class Colliders:
    def __init__(self, specs, precision: str, device: str, velocities=None):
        """``velocities``: (C, 3) initial linear velocities (the control ball's), else zero."""
        self.specs = tuple(specs)
        self._v0 = (np.zeros((len(self.specs), 3)) if velocities is None
                    else np.asarray(velocities, dtype=np.float64).reshape(-1, 3))
        self.count = c = len(self.specs)
        self.names = [s.name for s in self.specs]
        self.index = {n: i for i, n in enumerate(self.names)}
        self.kinds = tuple(k for k in COLLIDER_KINDS if any(s.kind == k for s in self.specs))
        self.device = device
        self._np = np.float64 if precision == "float64" else np.float32
        scalar = scalar_type(precision)
        self._scalar = scalar
        vec3 = wp.types.vector(3, scalar)
        quat_t = wp.types.quaternion(scalar)
        bounds, sizes = zip(*(bound_and_size(s) for s in self.specs)) if c else ((), ())
        self.bound = np.array(bounds, dtype=np.float64)
        self.kinematic = np.array([s.mode == "kinematic" for s in self.specs], dtype=bool)
        self._meshes = [wp.Mesh(points=wp.array(s.vertices.astype(np.float32), dtype=wp.vec3, device=device),
                                indices=wp.array(s.triangles.astype(np.int32).reshape(-1), dtype=wp.int32,
                                                 device=device)) if s.kind == "mesh" else None
                        for s in self.specs]  # kept alive: the kernels hold only their ids
        n = max(c, 1)  # Warp arrays of one dummy entry where there are none
        arr = lambda a, t: wp.array(np.asarray(a), dtype=t, device=device)  # noqa: E731
        self.kind_d = arr([COLLIDER_KINDS.index(s.kind) for s in self.specs] or [0], wp.int32)
        self.size_d = arr(np.array(sizes, dtype=self._np).reshape(-1, 3) if c else np.zeros((1, 3), self._np), vec3)
        self.bound_d = arr(self.bound.astype(self._np) if c else np.zeros(1, self._np), scalar)
        # the world box each posed shape fits in (upload and every substep's advance make it
        # tight; until then the bounding sphere's)
        self.extent_d = arr(np.repeat(self.bound.astype(self._np), 3).reshape(-1, 3) if c
                            else np.zeros((1, 3), self._np), vec3)
        self.mesh_d = arr([m.id if m is not None else 0 for m in self._meshes] or [0], wp.uint64)
        self.closed_d = arr([int(s.closed) for s in self.specs] or [1], wp.int32)
        self.driven_d = arr(self.kinematic.astype(np.int32) if c else np.zeros(1, np.int32), wp.int32)
        self.x_d = wp.zeros(n, dtype=vec3, device=device)
        self.q_d = wp.zeros(n, dtype=quat_t, device=device)
        self.v_d = wp.zeros(n, dtype=vec3, device=device)
        self.w_d = wp.zeros(n, dtype=vec3, device=device)
        self.e_d = wp.zeros(n, dtype=scalar, device=device)
        self.zeta_d = wp.zeros(n, dtype=scalar, device=device)
        self.mu_d = wp.full(n, -1.0, dtype=scalar, device=device)
        self.boff_d = wp.zeros(n, dtype=wp.int32, device=device)
        self.impulse_d = wp.zeros((n, WRENCH_LANES), dtype=wp.vec3d, device=device)
        self.moment_d = wp.zeros((n, WRENCH_LANES), dtype=wp.vec3d, device=device)
        if precision not in _POSE_KERNELS:
            _POSE_KERNELS[precision] = _make_pose_kernels(precision)
        self._advance, self._place = _POSE_KERNELS[precision]
        self.poses_d = wp.zeros((n, 13), dtype=scalar, device=device)  # the upload's one copy
        self._poses_h = wp.zeros((n, 13), dtype=scalar, device="cpu")  # its rows on the host
        self._poses_rows = self._poses_h.numpy()[:c]
        self._place_launch = None
        self.reset(0.0)

    # ---- state --------------------------------------------------------------------------------
    def reset(self, time: float):
        self.x = np.array([s.position for s in self.specs], dtype=np.float64).reshape(-1, 3)
        self.q = np.array([s.orientation for s in self.specs], dtype=np.float64).reshape(-1, 4)
        self.v = self._v0.copy()
        self.w = np.zeros((self.count, 3))
        self._update_moving()
        self._set = [None] * self.count  # (time, position, orientation) of the last set_pose
        self.impulse_d.zero_()
        self.moment_d.zero_()
        self._taken = np.zeros((self.count, 2, 3))  # sums at the last wrench() of each
        self._taken_time = np.full(self.count, time)
        self._last_wrench = np.zeros((self.count, 2, 3))
        self._sums = None  # the device's sums as the host last saw them (see take_sums)
        self._dirty = True

    def host_state(self) -> dict:
        """The host's poses, velocities, last set poses and wrench sums (a saved world)."""
        return {"x": self.x.copy(), "q": self.q.copy(), "v": self.v.copy(), "w": self.w.copy(),
                "taken": self._taken.copy(), "last_wrench": self._last_wrench.copy(),
                "taken_time": self._taken_time.copy(),
                "set": [None if s is None else [s[0], list(map(float, s[1])), list(map(float, s[2]))]
                        for s in self._set]}

    def restore_host_state(self, d: dict):
        """Back to a ``host_state``; the device poses follow at the next upload."""
        self.x, self.q, self.v, self.w = (np.asarray(d[k], dtype=np.float64).copy() for k in "xqvw")
        self._update_moving()
        self._taken = np.asarray(d["taken"], dtype=np.float64).copy()
        self._last_wrench = np.asarray(d["last_wrench"], dtype=np.float64).copy()
        self._taken_time = np.asarray(d["taken_time"], dtype=np.float64).copy()
        self._set = [None if s is None else (s[0], np.array(s[1]), np.array(s[2])) for s in d["set"]]
        self._sums = None
        self._dirty = True
        self.upload()

    def set_pose(self, name: str, time: float, position, orientation=None, velocity=None,
                 angular_velocity=None):
        """Pose a kinematic collider; None velocities: from this pose and the last one."""
        i = self.lookup(name)
        what = self.label(i)
        if not self.kinematic[i]:
            raise ValueError(f"{what} is static: only kinematic colliders can be moved")
        p = api_values.vector(position, 3, f"{what} position")
        for k, c in enumerate(p):
            limits.COORDINATE.check(float(c), f"{what} position[{k}]")
        q = self.q[i] if orientation is None else api_values.unit_quaternion(orientation, f"{what} orientation")
        last = self._set[i]
        dt = time - last[0] if last is not None else 0.0
        if velocity is None:
            velocity = (p - last[1]) / dt if dt > 0 else np.zeros(3)
        if angular_velocity is None:
            angular_velocity = (rotation_vector(quat.multiply(q, quat.conjugate(last[2]))) / dt
                                if dt > 0 else np.zeros(3))
        v = api_values.vector(velocity, 3, f"{what} velocity")
        w = api_values.vector(angular_velocity, 3, f"{what} angular velocity")
        for part, vec, rule in (("velocity", v, limits.SPEED), ("angular velocity", w, limits.ANGULAR_SPEED)):
            rule.check(float(np.linalg.norm(vec)), f"{what} {part.replace('velocity', 'speed')}")
        self.x[i], self.q[i], self.v[i], self.w[i] = p, q, v, w
        self._update_moving(i)
        self._set[i] = (time, p.copy(), q.copy())
        self._dirty = True

    def label(self, i: int) -> str:
        return "control sphere" if self.names[i] == "control_sphere" else f"collider {self.names[i]!r}"

    def lookup(self, name: str) -> int:
        if name not in self.index:
            raise KeyError(f"no collider named {name!r} (this scene has: "
                           f"{', '.join(self.names) or 'none'})")
        return self.index[name]

    def set_materials(self, e: np.ndarray, zeta: np.ndarray, mu: np.ndarray, boff: np.ndarray):
        """Each collider's restitution, damping ratio, friction (-1: the particle's own) and the
        offset of its bounce table (the World resolves the scene's defaults)."""
        if self.count:
            self.e_d.assign(e.astype(self._np))
            self.zeta_d.assign(zeta.astype(self._np))
            self.mu_d.assign(mu.astype(self._np))
            self.boff_d.assign(boff.astype(np.int32))

    # ---- stepping -----------------------------------------------------------------------------
    def upload(self):
        """Before a step call: the host's exact poses and velocities to the device."""
        if not self.count or not (self._dirty or self.moving):
            return
        rows = self._poses_rows
        rows[:, 0:3], rows[:, 3:7], rows[:, 7:10], rows[:, 10:13] = self.x, self.q, self.v, self.w
        # from pageable memory: the copy takes the rows before it returns, so the host may write
        # the next pose at once, even while the device is still busy with an earlier call
        wp.copy(self.poses_d, self._poses_h)
        if self._place_launch is None:  # the same arrays every time: packed once
            self._place_launch = wp.launch(
                self._place, dim=self.count, device=self.device, record_cmd=True,
                inputs=[self.poses_d, self.x_d, self.q_d, self.v_d, self.w_d, self.kind_d, self.size_d,
                        self.bound_d, self.extent_d])
        self._place_launch.launch()
        self._dirty = False

    @property
    def moving(self) -> bool:
        return bool(self._moving)

    def _update_moving(self, i: int | None = None):
        """Which colliders have a velocity (asked by every step call: kept, not recomputed);
        ``i``: only that one changed."""
        if i is None:
            self._moving = np.flatnonzero(np.any(self.v != 0.0, axis=1) | np.any(self.w != 0.0, axis=1)).tolist()
            return
        now = bool(self.v[i].any() or self.w[i].any())
        if now != (i in self._moving):
            self._moving = sorted(set(self._moving) ^ {i})

    def advance_device(self, dt: float):
        """One substep of the kinematic colliders' motion on the device."""
        wp.launch(self._advance, dim=self.count, device=self.device,
                  inputs=[self.x_d, self.q_d, self.v_d, self.w_d, self._scalar(dt), self.kind_d,
                          self.size_d, self.bound_d, self.extent_d])

    def advance_host(self, duration: float):
        """The same motion over a step call, in closed form; a collider coasting out of the
        accepted space stops at its edge."""
        stopped = False
        for i in self._moving:
            p = self.x[i] + self.v[i] * duration
            q = quat.multiply_one(rotation(self.w[i] * duration), self.q[i])
            self.q[i] = q / np.linalg.norm(q)
            if np.abs(p).max() > limits.COORDINATE.hi:
                p = np.clip(p, limits.COORDINATE.lo, limits.COORDINATE.hi)
                self.v[i] = 0.0
                self._dirty = stopped = True
            self.x[i] = p
        if stopped:
            self._update_moving()

    def fastest_surface(self) -> float:
        """The fastest point of any collider's surface (|v| + |w| bound), for the substeps."""
        moving = self._moving  # the others' surfaces stand still
        if not moving:
            return 0.0
        return float(np.max(np.linalg.norm(self.v[moving], axis=1)
                            + np.linalg.norm(self.w[moving], axis=1) * self.bound[moving]))

    def kernel_args(self, struct_type):
        """The step kernel's ColliderArgs (kernel_args.py) over these device arrays."""
        return fill(struct_type, count=self.count, kind=self.kind_d, size=self.size_d, bound=self.bound_d,
                    extent=self.extent_d, mesh=self.mesh_d, closed=self.closed_d, x=self.x_d, q=self.q_d,
                    v=self.v_d, w=self.w_d,
                    driven=self.driven_d, e=self.e_d, zeta=self.zeta_d, boff=self.boff_d, mu=self.mu_d,
                    impulse=self.impulse_d, moment=self.moment_d)

    # ---- reaction -----------------------------------------------------------------------------
    def take_sums(self, sums: np.ndarray):
        """(C, 2, 3) impulse and moment sums, lanes added, as a step call's status read copied
        them: a wrench read between step calls then needs no copy of its own."""
        self._sums = np.array(sums, dtype=np.float64).reshape(self.count, 2, 3)

    def forget_sums(self):
        """The device's sums were written other than by a step (a saved world loaded)."""
        self._sums = None

    def _summed(self) -> np.ndarray:
        if self._sums is None:  # the lanes added in the status kernel's order: the same bits
            sums = np.zeros((self.count, 2, 3))
            for k, lanes in enumerate((self.impulse_d.numpy(), self.moment_d.numpy())):
                for lane in range(WRENCH_LANES):
                    sums[:, k] += lanes[:self.count, lane]
            self._sums = sums
        return self._sums

    def wrench(self, name: str, time: float) -> tuple[np.ndarray, np.ndarray]:
        """(force (3,), torque (3,) about the collider's origin) the particles exerted on it,
        world frame, averaged since the last call for this collider. With no simulation time
        since then (paused) the last average again: the load is still there."""
        i = self.lookup(name)
        span = time - self._taken_time[i]
        if span <= 0:
            return self._last_wrench[i][0].copy(), self._last_wrench[i][1].copy()
        sums = self._summed()[i].copy()
        delta = sums - self._taken[i]
        self._taken[i], self._taken_time[i] = sums, time
        self._last_wrench[i] = delta / span
        return self._last_wrench[i][0].copy(), self._last_wrench[i][1].copy()
