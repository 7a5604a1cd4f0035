"""KinematicInputs: the pose input of every kinematic collider of a World, for any front end.

Each collider has its own PoseGate (frame, coordinates, implied speeds, jumps); a pose that passes
goes to the World with the velocities the gate derived, and a collider that has coasted HOLD_AFTER
of simulation time without a pose is stopped where it is. ``step`` runs the World in chunks that
end where a hold falls due, so a collider stops on time whatever the chunk size.
"""
from __future__ import annotations

import numpy as np

from .pose_gate import PoseGate, PoseRefused

CONTROL_SPHERE = "control_sphere"


def pose_topic(name: str) -> str:
    """The topic that poses collider ``name``: control_sphere/pose for the control ball (the name
    its drivers and the README know), colliders/<name>/pose for every other."""
    return f"{CONTROL_SPHERE}/pose" if name == CONTROL_SPHERE else f"colliders/{name}/pose"


def follows_orientation(name: str) -> bool:
    """control_sphere/pose moves the ball and nothing more: its orientation is not read, so a pose
    with any quaternion moves it (the interface the README gives that topic)."""
    return name != CONTROL_SPHERE


class KinematicInputs:
    def __init__(self, world, sim_time: float):
        self.world = world
        self.gates = {s.name: PoseGate(s.name, sim_time) for s in world.collider_specs
                      if s.mode == "kinematic"}

    @property
    def names(self) -> list[str]:
        """The kinematic colliders, in index order."""
        return list(self.gates)

    @property
    def static_names(self) -> list[str]:
        """The colliders that take no pose, in index order."""
        return [n for n in self.world.collider_names if n not in self.gates]

    @property
    def listened(self) -> list[str]:
        """Every collider whose pose topic a front end listens to: the static ones too (their
        poses are refused with the reason, not dropped unheard), and control_sphere always (a
        scene without the ball says so)."""
        names = self.world.collider_names
        return names if CONTROL_SPHERE in names else [CONTROL_SPHERE, *names]

    def restart(self, sim_time: float):
        for gate in self.gates.values():
            gate.restart(sim_time)

    def offer(self, name: str, position, orientation, stamp: float, frame_id: str,
              expected_frame: str, sim_time: float):
        """Check a pose of collider ``name`` (orientation x y z w) and give it to the World;
        PoseRefused says why a pose is not followed."""
        gate = self.gates.get(name)
        if gate is None:
            if name in self.world.collider_names:
                raise PoseRefused("static", f"collider {name!r} is static: it takes no pose "
                                            f"(mode: kinematic in the scene makes it movable)")
            raise PoseRefused("scene", f"this scene has no {name}")
        p = np.asarray(position, dtype=np.float64)
        here, _ = self.world.collider_pose(name)
        velocity = gate.check(p, stamp, frame_id, expected_frame, here, sim_time)
        q, omega = None, np.zeros(3)
        if follows_orientation(name):
            q, omega = gate.angular_velocity(orientation, stamp)
        try:
            self.world.set_collider_pose(name, p, q, velocity, omega)
        except ValueError as exc:  # the World's own rule, should it be stricter than the gate's
            raise PoseRefused("world", str(exc)) from None
        gate.accepted(p, stamp, bool(np.any(velocity) or np.any(omega)), sim_time, q)

    # ---- hold timeout -------------------------------------------------------------------------
    def stop_due(self, sim_time: float):
        """Stop every collider that has coasted HOLD_AFTER without a pose (where it is now)."""
        for name, gate in self.gates.items():
            if gate.hold_due(sim_time):
                self.world.stop_collider(name)
                gate.held()

    def steps_before_hold(self, sim_time: float, dt: float) -> int | None:
        due = [g.steps_before_hold(sim_time, dt) for g in self.gates.values()]
        due = [d for d in due if d is not None]
        return min(due) if due else None

    def step(self, k: int, sim_time: float) -> int:
        """Stop what is due, then step the World up to ``k`` steps, no further than the next hold;
        returns the steps taken (at least one)."""
        self.stop_due(sim_time)
        until_hold = self.steps_before_hold(sim_time, self.world.dt)
        k = min(k, until_hold) if until_hold else k
        self.world.step(k)
        return k
