"""Markers for the colliders (namespace "colliders", id = collider index): a SPHERE, a CUBE, a
CYLINDER, a capsule as a CYLINDER and its two end SPHEREs, a mesh as a TRIANGLE_LIST in the
collider's frame. Static colliders grey, kinematic ones orange like the control ball (which keeps
its own "control_sphere" marker)."""
from __future__ import annotations

import numpy as np

from impetus_ros.physics import quaternions

from .body_markers import CUBE, CYLINDER, BodyMarker

SPHERE, TRIANGLE_LIST = 2, 11
STATIC_COLOUR = (0.30, 0.38, 0.50, 0.6)  # slate: apart from the floor and the grains
KINEMATIC_COLOUR = (1.0, 0.55, 0.15, 0.8)


def collider_markers(specs, poses) -> list[tuple[int, BodyMarker]]:
    """(collider index, marker) pairs from World.collider_specs and each one's (position,
    orientation); the control sphere is left out (its marker is drawn on its own)."""
    out = []
    for i, (spec, (x, q)) in enumerate(zip(specs, poses)):
        if spec.name == "control_sphere":
            continue
        colour = KINEMATIC_COLOUR if spec.mode == "kinematic" else STATIC_COLOUR
        pose = (*x, *q)
        p = spec.params
        if spec.kind == "sphere":
            d = 2.0 * float(p["radius"])
            out.append((i, BodyMarker(SPHERE, pose, (d, d, d), colour)))
        elif spec.kind == "box":
            out.append((i, BodyMarker(CUBE, pose, tuple(float(s) for s in p["size"]), colour)))
        elif spec.kind == "cylinder":
            d = 2.0 * float(p["radius"])
            out.append((i, BodyMarker(CYLINDER, pose, (d, d, float(p["length"])), colour)))
        elif spec.kind == "capsule":
            d, half = 2.0 * float(p["radius"]), 0.5 * float(p["length"])
            out.append((i, BodyMarker(CYLINDER, pose, (d, d, 2.0 * half), colour)))
            for end in (-half, half):  # the caps, at the segment's ends along local z
                c = np.asarray(x) + quaternions.rotate(q, [0.0, 0.0, end])
                out.append((i, BodyMarker(SPHERE, (*c, *q), (d, d, d), colour)))
        else:  # mesh: its triangles' corners, three points a triangle
            points = spec.vertices[spec.triangles.reshape(-1)]
            out.append((i, BodyMarker(TRIANGLE_LIST, pose, (1.0, 1.0, 1.0), colour, points)))
    return out
