"""Markers for the rigid bodies (namespace "bodies", id = body index), drawn after the particles:
a CUBE for a box, a CYLINDER for a cylinder (both z-up in the body frame, as RViz draws them), and
the body's own spheres as a SPHERE_LIST for a cluster or a mesh. One colour per body, the same in
every message."""
from __future__ import annotations

import colorsys

import numpy as np

from impetus_ros.physics import quaternions

from .marker_types import CUBE, CYLINDER, SPHERE_LIST
from .markers import ShapeMarker

NAMESPACE = "bodies"


def body_color(index: int) -> tuple[float, float, float, float]:
    """Distinct, stable hues (golden-ratio steps), none of them the particles' blue-red ramp."""
    h = (0.13 + 0.618034 * index) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.55, 0.95)
    return (r, g, b, 1.0)


def body_markers(shapes, state: dict, spheres: dict) -> list[ShapeMarker]:
    """One marker per body from World.body_shapes, World.body_state() and World.body_spheres()."""
    out = []
    x, q = state["position"].astype(np.float64), state["orientation"].astype(np.float64)
    for b, shape in enumerate(shapes):
        centre = x[b] + quaternions.rotate(q[b], shape.shape_origin)  # the generator's origin
        pose = (*centre, *q[b])
        p = shape.params
        if shape.kind == "box":
            out.append(ShapeMarker(NAMESPACE, b, CUBE, pose, tuple(float(s) for s in p["size"]),
                                   body_color(b)))
        elif shape.kind == "cylinder":
            d = 2.0 * float(p["radius"])
            out.append(ShapeMarker(NAMESPACE, b, CYLINDER, pose, (d, d, float(p["length"])),
                                   body_color(b)))
        else:
            mine = spheres["body"] == b
            d = 2.0 * float(np.median(spheres["radius"][mine]))
            out.append(ShapeMarker(NAMESPACE, b, SPHERE_LIST, (0, 0, 0, 0, 0, 0, 1), (d, d, d),
                                   body_color(b), spheres["position"][mine].astype(np.float64)))
    return out
