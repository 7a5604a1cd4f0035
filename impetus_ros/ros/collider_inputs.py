"""Pose topics of the kinematic colliders: one PoseStamped subscription each (control_sphere/pose
for the control ball, colliders/<name>/pose for the others), every pose checked by its own
BallInput (frame, coordinates, implied speeds, jumps) before the World takes it, and each
collider stopped once it has coasted HOLD_AFTER of simulation time without a pose."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped

from .ball_input import BallInput, PoseRefused
from .guards import guarded


def pose_topic(name: str) -> str:
    return "control_sphere/pose" if name == "control_sphere" else f"colliders/{name}/pose"


class ColliderInputs:
    def __init__(self, node, world, sim_time: float, frame_id, reject):
        """``frame_id``: () -> the frame poses must be in; ``reject(kind, text)``: the throttled log."""
        self.node, self.world, self.frame_id, self.reject = node, world, frame_id, reject
        kinematic = [s.name for s in world.collider_specs if s.mode == "kinematic"]
        self.inputs = {name: BallInput(sim_time) for name in kinematic}
        names = kinematic if "control_sphere" in kinematic else ["control_sphere", *kinematic]
        for name in names:  # control_sphere/pose always: a scene without the ball says so
            node.create_subscription(PoseStamped, pose_topic(name),
                                     guarded(node, pose_topic(name), lambda msg, n=name: self.on_pose(n, msg)), 10)

    def restart(self, sim_time: float):
        for i in self.inputs.values():
            i.restart(sim_time)

    def on_pose(self, name: str, msg: PoseStamped):
        w, pos, o = self.world, msg.pose.position, msg.pose.orientation
        p = np.array([pos.x, pos.y, pos.z])
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        sim_time = self.node.sim_time
        topic = pose_topic(name)
        try:
            if name not in self.inputs:
                raise PoseRefused("scene", "this scene has no control_sphere" if name == "control_sphere"
                                  else f"collider {name!r} is not kinematic")
            inp = self.inputs[name]
            here, _ = w.collider_pose(name)
            velocity = inp.check(p, stamp, msg.header.frame_id, self.frame_id(), here, sim_time)
            q, omega = (None, np.zeros(3))
            if name != "control_sphere":  # a sphere has no orientation worth following
                q, omega = inp.angular_velocity([o.x, o.y, o.z, o.w], stamp)
            try:
                w.set_collider_pose(name, p, q, velocity, omega)
            except ValueError as exc:  # the World's own rule, should it be stricter than ours
                raise PoseRefused("world", str(exc)) from None
        except PoseRefused as exc:
            self.reject(exc.kind, f"{topic} rejected: {exc}")
            return
        inp.accepted(p, stamp, bool(np.any(velocity) or np.any(omega)), sim_time, q)

    # ---- hold timeout -------------------------------------------------------------------------
    def stop_due(self, sim_time: float):
        """Stop every collider that has coasted HOLD_AFTER without a pose (where it is now)."""
        for name, inp in self.inputs.items():
            if inp.hold_due(sim_time):
                self.world.stop_collider(name)
                inp.held()

    def steps_before_hold(self, sim_time: float, dt: float) -> int | None:
        due = [i.steps_before_hold(sim_time, dt) for i in self.inputs.values()]
        due = [d for d in due if d is not None]
        return min(due) if due else None
