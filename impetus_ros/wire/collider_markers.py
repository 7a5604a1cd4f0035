"""Markers for the colliders (namespace "colliders", ids 3 x collider index + k): a SPHERE, a CUBE,
a CYLINDER, a capsule as a CYLINDER and its two end SPHEREs, a mesh as a TRIANGLE_LIST in the
collider's frame. Static colliders grey, kinematic ones orange.

The collider named control_sphere (the scene's control ball) is drawn in a namespace of its own,
"control_sphere" id 0, in its own colour: RViz configurations, Foxglove layouts and recorded bags
know the ball by that marker."""
from __future__ import annotations

import numpy as np

from impetus_ros.physics import quaternions

from .marker_types import CUBE, CYLINDER, SPHERE, TRIANGLE_LIST
from .markers import ShapeMarker

NAMESPACE = "colliders"
STATIC_COLOUR = (0.30, 0.38, 0.50, 0.6)  # slate: apart from the floor and the grains
KINEMATIC_COLOUR = (1.0, 0.55, 0.15, 0.8)
CONTROL_SPHERE = "control_sphere"
CONTROL_SPHERE_COLOUR = (1.0, 0.4, 0.1, 0.8)


def collider_markers(specs, poses) -> list[ShapeMarker]:
    """The markers of every collider, from World.collider_specs and each one's (position,
    orientation)."""
    out = []
    for i, (spec, (x, q)) in enumerate(zip(specs, poses)):
        if spec.name == CONTROL_SPHERE:
            ns, first, colour = CONTROL_SPHERE, 0, CONTROL_SPHERE_COLOUR
        else:
            ns, first = NAMESPACE, 3 * i
            colour = KINEMATIC_COLOUR if spec.mode == "kinematic" else STATIC_COLOUR
        for k, (mtype, pose, scale, points) in enumerate(shape_parts(spec, x, q)):
            out.append(ShapeMarker(ns, first + k, mtype, pose, scale, colour, points))
    return out


def shape_parts(spec, x, q) -> list[tuple]:
    """(marker type, pose, scale, points) of each marker that draws the collider at (x, q)."""
    pose = (*x, *q)
    p = spec.params
    if spec.kind == "sphere":
        d = 2.0 * float(p["radius"])
        return [(SPHERE, pose, (d, d, d), None)]
    if spec.kind == "box":
        return [(CUBE, pose, tuple(float(s) for s in p["size"]), None)]
    if spec.kind == "cylinder":
        d = 2.0 * float(p["radius"])
        return [(CYLINDER, pose, (d, d, float(p["length"])), None)]
    if spec.kind == "capsule":
        d, half = 2.0 * float(p["radius"]), 0.5 * float(p["length"])
        parts = [(CYLINDER, pose, (d, d, 2.0 * half), None)]
        for end in (-half, half):  # the caps, at the segment's ends along local z
            c = np.asarray(x) + quaternions.rotate(q, [0.0, 0.0, end])
            parts.append((SPHERE, (*c, *q), (d, d, d), None))
        return parts
    # mesh: its triangles' corners, three points a triangle
    return [(TRIANGLE_LIST, pose, (1.0, 1.0, 1.0), spec.vertices[spec.triangles.reshape(-1)])]
