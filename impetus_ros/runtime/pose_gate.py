"""PoseGate: the check of each pose a kinematic collider is given (control_sphere/pose,
colliders/<name>/pose), and the collider's velocity, linear and angular, derived from successive
poses.

One clock, simulation time (the /clock sim_node publishes): pose stamps are compared with each
other (a driver stamps its poses with /clock), and the elapsed time the speed check and the hold
timeout use is the front end's simulation time, never wall time. So a collider behaves the same
at any real-time factor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impetus_ros.physics import api_values, limits, quaternions

HOLD_AFTER = 0.5  # s of simulation time without a pose: the collider stops (no dead reckoning into the void)
STAMP_GAP = 1.0  # s: stamps farther apart give no velocity (the driver paused or restarted)


class PoseRefused(ValueError):
    """A pose the collider does not follow; ``kind`` keys the log throttle (one per kind)."""

    def __init__(self, kind: str, why: str):
        super().__init__(why)
        self.kind = kind


@dataclass
class _Accepted:
    stamp: float  # header stamp, s (0: none)
    position: np.ndarray
    sim_time: float  # simulation time when it was accepted
    orientation: np.ndarray | None = None


class PoseGate:
    """One kinematic collider's gate: the last accepted pose and the hold timer. ``name``: the
    collider's, for the refusals' words."""

    def __init__(self, name: str, sim_time: float = 0.0):
        self.name = name
        self.restart(sim_time)

    def restart(self, sim_time: float):
        """At start and reset: the next pose is compared with the collider where it then is."""
        self._last: _Accepted | None = None
        self._since = sim_time
        self._hold_at: float | None = None

    def check(self, position, stamp: float, frame_id: str, expected_frame: str,
              here: np.ndarray, sim_time: float) -> np.ndarray:
        """The collider's velocity for this pose (``here``: where it is now), or PoseRefused
        saying why not."""
        # An empty frame_id is no frame at all, not "the expected one": refused like any other.
        if frame_id.lstrip("/") != expected_frame.lstrip("/"):  # tf2 drops a leading /
            raise PoseRefused("frame", f"frame_id {frame_id!r}, expected {expected_frame!r}")
        p = np.asarray(position, dtype=np.float64)
        try:
            for i, c in enumerate(p):
                limits.COORDINATE.check(float(c), f"position[{i}]")
        except ValueError as exc:
            raise PoseRefused("position", str(exc)) from None
        interval, unusable = self._interval(stamp)
        if interval is not None:
            velocity = (p - self._last.position) / interval
            try:
                limits.SPEED.check(float(np.linalg.norm(velocity)), f"{self.name}'s implied speed")
            except ValueError as exc:
                raise PoseRefused("speed", f"{exc} (stamps {interval:.3g} s apart)") from None
            return velocity
        # No usable stamp interval: the jump must still be possible in the simulation time that
        # has passed, or an odd stamp would let any teleport through.
        ref, since = (self._last.position, self._last.sim_time) if self._last else (here, self._since)
        jump = float(np.linalg.norm(p - np.asarray(ref, dtype=np.float64)))
        elapsed = sim_time - since
        context = (f"{jump:.3g} m in {elapsed:.3g} s of simulation time since the "
                   f"{'last accepted pose' if self._last else 'start or reset'}; stamp {unusable}")
        if jump > 0.0 and elapsed <= 0.0:
            raise PoseRefused("speed", f"{self.name} cannot jump with no simulation time elapsed ({context})")
        try:
            limits.SPEED.check(jump / elapsed if jump > 0.0 else 0.0, f"{self.name}'s implied speed")
        except ValueError as exc:
            raise PoseRefused("speed", f"{exc} ({context})") from None
        return np.zeros(3)

    def _interval(self, stamp: float) -> tuple[float | None, str]:
        """(seconds since the last accepted stamp, "") when usable for a velocity, else (None, why)."""
        if self._last is None:
            return None, "not compared (first pose)"
        if stamp <= 0.0 or self._last.stamp <= 0.0:
            return None, "zero"
        d = stamp - self._last.stamp
        if d <= 0.0:
            return None, f"not after the previous one ({d:+.3g} s)"
        if d >= STAMP_GAP:
            return None, f"{d:.3g} s after the previous one (>= {STAMP_GAP:g} s)"
        return d, ""

    def angular_velocity(self, orientation, stamp: float) -> tuple[np.ndarray, np.ndarray]:
        """(unit orientation, angular velocity from the last accepted orientation over the stamp
        interval; zeros without a usable interval), or PoseRefused for a quaternion that is not
        finite and non-zero, or a turn faster than limits.ANGULAR_SPEED."""
        try:
            q = api_values.unit_quaternion(orientation, "orientation")
        except ValueError as exc:
            raise PoseRefused("orientation", str(exc)) from None
        interval, _ = self._interval(stamp)
        if interval is None or self._last is None or self._last.orientation is None:
            return q, np.zeros(3)
        turn = quaternions.multiply(q, quaternions.conjugate(self._last.orientation))
        turn = turn if turn[3] >= 0 else -turn  # the short way round
        s = float(np.linalg.norm(turn[:3]))
        omega = (turn[:3] / s * 2.0 * math.atan2(s, turn[3]) if s > 1e-15 else 2.0 * turn[:3]) / interval
        try:
            limits.ANGULAR_SPEED.check(float(np.linalg.norm(omega)), f"{self.name}'s implied angular speed")
        except ValueError as exc:
            raise PoseRefused("speed", f"{exc} (stamps {interval:.3g} s apart)") from None
        return q, omega

    def accepted(self, position, stamp: float, moving: bool, sim_time: float, orientation=None):
        """The World took the pose: it becomes the reference, and the hold timer restarts."""
        self._last = _Accepted(stamp, np.asarray(position, dtype=np.float64).copy(), sim_time,
                               None if orientation is None else np.asarray(orientation, dtype=np.float64))
        self._hold_at = sim_time + HOLD_AFTER if moving else None

    # ---- hold timeout (simulation time) ---------------------------------------------------------
    def hold_due(self, sim_time: float) -> bool:
        """The collider has moved on its last velocity for HOLD_AFTER without a pose: stop it now."""
        return self._hold_at is not None and sim_time >= self._hold_at - 1e-12

    def held(self):
        self._hold_at = None

    def steps_before_hold(self, sim_time: float, dt: float) -> int | None:
        """Steps of ``dt`` until the hold is due (at least 1), or None when none is pending:
        a chunk of steps ends there, so the collider stops on time whatever the chunk size."""
        if self._hold_at is None:
            return None
        return max(1, math.ceil((self._hold_at - sim_time) / dt - 1e-9))
