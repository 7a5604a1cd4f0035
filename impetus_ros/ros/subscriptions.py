"""Pose topics of the colliders: one PoseStamped subscription each (control_sphere/pose for the
control ball, colliders/<name>/pose for the others); every pose goes through the runtime's
KinematicInputs (its collider's PoseGate, then the World), and a refusal goes to the throttled
log. A static collider's topic is listened to as well, so a pose sent there is refused with the
reason instead of vanishing unheard."""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped

from impetus_ros.runtime.inputs import KinematicInputs, pose_topic
from impetus_ros.runtime.pose_gate import PoseRefused

from .guards import guarded


class PoseSubscriptions:
    def __init__(self, node, inputs: KinematicInputs, frame_id, reject):
        """``frame_id``: () -> the frame poses must be in; ``reject(kind, text)``: the throttled log."""
        self.node, self.inputs, self.frame_id, self.reject = node, inputs, frame_id, reject
        for name in inputs.listened:
            topic = pose_topic(name)
            node.create_subscription(PoseStamped, topic,
                                     guarded(node, topic, lambda msg, n=name: self.on_pose(n, msg)), 10)
        static = inputs.static_names
        if static:
            node.get_logger().info(
                f"static colliders take no pose: {', '.join(static)} (a pose on "
                f"{', '.join(pose_topic(n) for n in static)} is refused)")

    def on_pose(self, name: str, msg: PoseStamped):
        pos, o, stamp = msg.pose.position, msg.pose.orientation, msg.header.stamp
        try:
            self.inputs.offer(name, [pos.x, pos.y, pos.z], [o.x, o.y, o.z, o.w],
                              stamp.sec + 1e-9 * stamp.nanosec, msg.header.frame_id,
                              self.frame_id(), self.node.sim_time)
        except PoseRefused as exc:
            self.reject(exc.kind, f"{pose_topic(name)} rejected: {exc}")
