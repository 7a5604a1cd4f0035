"""Markers for the rigid bodies (namespace "bodies", id = body index), drawn after the particles:
a CUBE for a box, a CYLINDER for a cylinder (both z-up in the body frame, as RViz draws them), and
the body's own spheres as a SPHERE_LIST for a cluster or a mesh (every stride-th of them, its
first kept, when a bound on the spheres drawn asks for fewer). One colour per body, the same in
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


def draws_spheres(shape) -> bool:
    """Whether a body is drawn as its spheres (a SPHERE_LIST), not as one solid marker."""
    return shape.kind not in ("box", "cylinder")


def _by_body(spheres: dict, count: int, stride: int) -> tuple[list, list]:
    """Each body's drawn sphere positions (its 1st, (1 + stride)-th, ... sphere in the World's
    order) and the median diameter of all its spheres: one grouping pass, not a scan of every
    sphere per body."""
    body = np.asarray(spheres["body"])
    order = np.argsort(body, kind="stable")  # grouped by body, each in the World's order
    ordered = body[order]
    rank = np.arange(len(body)) - np.searchsorted(ordered, ordered)  # within its body
    drawn = order[rank % stride == 0]
    bounds = np.arange(1, count)
    diameters = [2.0 * float(np.median(r)) if len(r) else 0.0
                 for r in np.split(np.asarray(spheres["radius"])[order], np.searchsorted(ordered, bounds))]
    points = np.split(np.asarray(spheres["position"])[drawn], np.searchsorted(body[drawn], bounds))
    return points, diameters


def body_markers(shapes, state: dict, spheres: dict, stride: int = 1) -> list[ShapeMarker]:
    """One marker per body from World.body_shapes, World.body_state() and World.body_spheres();
    a body drawn as its spheres shows every ``stride``-th of them."""
    out = []
    x, q = state["position"].astype(np.float64), state["orientation"].astype(np.float64)
    points, diameters = _by_body(spheres, len(shapes), stride)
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
            d = diameters[b]
            out.append(ShapeMarker(NAMESPACE, b, SPHERE_LIST, (0, 0, 0, 0, 0, 0, 1), (d, d, d),
                                   body_color(b), points[b].astype(np.float64)))
    return out
