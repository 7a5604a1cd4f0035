"""The markers that draw a World's scene after its particles: the rigid bodies, the colliders and
the planes, at the World's current poses."""
from __future__ import annotations

import numpy as np

from impetus_ros.wire.body_markers import body_markers
from impetus_ros.wire.collider_markers import NAMESPACE as COLLIDERS
from impetus_ros.wire.collider_markers import collider_markers
from impetus_ros.wire.markers import ShapeMarker, plane_markers

SPEED_COLOUR_MAX = 1.0  # m/s: the particles' colour ramp is red from here on


def marker_diameter(radius: np.ndarray) -> float:
    """A SPHERE_LIST has one scale for all its spheres: the median diameter."""
    return 2.0 * float(np.median(radius)) if len(radius) else 0.0


def scene_shapes(world, body_state: dict | None = None, stride: int = 1) -> list[ShapeMarker]:
    """Bodies, the control ball, planes, then the other colliders: the order sim_node's
    particles/markers keeps. ``body_state``: World.body_state() when the caller has it already;
    ``stride``: a body drawn as its spheres shows every stride-th (marker_budget.py)."""
    bodies = []
    if world.body_count:
        state = world.body_state() if body_state is None else body_state
        bodies = body_markers(world.body_shapes, state, world.body_spheres(), stride)
    colliders = collider_markers(world.collider_specs,
                                 [world.collider_pose(n) for n in world.collider_names])
    own = [m for m in colliders if m.ns != COLLIDERS]
    rest = [m for m in colliders if m.ns == COLLIDERS]
    return [*bodies, *own, *plane_markers(world.planes), *rest]
