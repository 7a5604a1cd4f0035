"""The ``sensors:`` list: depth cameras and height maps that look at the world.

    sensors:
      - name: front
        depth_camera: {width: 640, height: 480, horizontal_fov: 1.047, near: 0.05, far: 10.0}
        position: [0.4, 0.0, 0.5]
        orientation: [0.0, 0.2588, 0.0, 0.9659]   # x y z w of the camera body (x forward, REP-103)
        rate_hz: 30
        attach_to: scoop                          # a collider's name, or {body: INDEX}
      - name: bed
        height_map: {lower: [-0.3, -0.3], upper: [0.3, 0.3], resolution: 0.005, floor: 0.0}
        rate_hz: 10

A camera's pose is its body frame's (x forward, y left, z up); its images are in the optical
frame (z forward, x right, y down). With ``attach_to`` the pose is relative to that collider's
(or body's) frame and moves with it. A height map's cells are ``resolution`` squares from
``lower`` on; the last row and column end at or past ``upper``. Imports no Warp.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import limits
from .readers import fail, frozen, integer, mapping, quaternion, quote, ranged, topic_name, vector

MAX_SENSORS = 32
MAX_PIXELS = 4096 * 4096   # a camera's width x height, a height map's cells
_ITEM = {"name", "depth_camera", "height_map", "position", "orientation", "rate_hz", "attach_to"}
_CAMERA = {"width", "height", "horizontal_fov", "near", "far"}
_HEIGHT = {"lower", "upper", "resolution", "floor"}
_IDENTITY = (0.0, 0.0, 0.0, 1.0)
RATE = limits.Range(0.0, 1000.0, unit="Hz", lo_open=True)
FOV = limits.Range(math.radians(1.0), math.radians(170.0), unit="rad")
DISTANCE = limits.Range(0.0, 1.0e4, unit="m", lo_open=True)


@dataclass(frozen=True)
class DepthCameraSpec:
    width: int
    height: int
    horizontal_fov: float  # rad
    near: float            # m along the optical axis; nearer or farther reads NaN
    far: float

    @property
    def focal(self) -> float:
        """fx = fy in pixels (square pixels)."""
        return 0.5 * self.width / math.tan(0.5 * self.horizontal_fov)

    def intrinsics(self) -> np.ndarray:
        """K (3, 3): the principal point at the image's centre, pixel centres at integers."""
        f = self.focal
        return np.array([[f, 0.0, 0.5 * (self.width - 1)], [0.0, f, 0.5 * (self.height - 1)],
                         [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class HeightMapSpec:
    lower: np.ndarray   # (2,) x y of the first cell's corner
    resolution: float   # m, a cell's edge
    cells: tuple[int, int]  # (along x, along y)
    floor: float        # z where a column holds nothing

    @property
    def upper(self) -> np.ndarray:
        return self.lower + self.resolution * np.array(self.cells, float)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x of each column's centre, y of each row's."""
        half = 0.5 * self.resolution
        return (self.lower[0] + half + self.resolution * np.arange(self.cells[0]),
                self.lower[1] + half + self.resolution * np.arange(self.cells[1]))


@dataclass(frozen=True)
class SensorSpec:
    name: str
    kind: str  # "depth_camera" | "height_map"
    params: DepthCameraSpec | HeightMapSpec
    rate_hz: float
    position: np.ndarray = field(default_factory=lambda: frozen(np.zeros(3)))  # camera body, world or attach_to frame
    orientation: np.ndarray = field(default_factory=lambda: frozen(_IDENTITY))  # x y z w
    attach_to: str | int | None = None  # a collider's name, a body's index, or None (the world)


def parse_sensors(items: Any, path: str, colliders: tuple, body_count: int | None) -> tuple[SensorSpec, ...]:
    """``body_count`` None: not known yet (a saved world's bodies), any index is taken."""
    if items is None:
        return ()
    if not isinstance(items, list):
        fail(path, f"must be a list, got {type(items).__name__}")
    if len(items) > MAX_SENSORS:
        fail(path, f"{len(items)} sensors, more than {MAX_SENSORS}")
    seen: dict[str, str] = {}
    out = []
    for i, item in enumerate(items):
        spec = _sensor(item, f"{path}[{i}]", seen, {c.name for c in colliders}, body_count)
        seen[spec.name] = f"{path}[{i}]"
        out.append(spec)
    return tuple(out)


def _sensor(item: Any, path: str, seen: dict, colliders: set, body_count: int) -> SensorSpec:
    item = mapping(item, path, _ITEM, {"name"})
    name = topic_name(item["name"], f"{path}.name", seen, "the topics sensors/<name>/...")
    kinds = [k for k in ("depth_camera", "height_map") if k in item]
    if len(kinds) != 1:
        fail(path, f"needs exactly one of depth_camera, height_map, got {', '.join(kinds) or 'none'}")
    kind = kinds[0]
    if "rate_hz" not in item:
        fail(f"{path}.rate_hz", "required key is missing")
    rate = ranged(item["rate_hz"], f"{path}.rate_hz", RATE)
    if kind == "height_map":
        for key in ("position", "orientation", "attach_to"):
            if key in item:
                fail(f"{path}.{key}", "a height map looks straight down from above everything: "
                                      "it has no pose")
        return SensorSpec(name, kind, height_map_spec(item[kind], f"{path}.height_map"), rate)
    if "position" not in item:
        fail(f"{path}.position", "required key is missing")
    return SensorSpec(name, kind, depth_camera_spec(item[kind], f"{path}.depth_camera"), rate,
                      frozen(vector(item["position"], f"{path}.position", limits.COORDINATE)),
                      frozen(quaternion(item.get("orientation", list(_IDENTITY)), f"{path}.orientation")),
                      _attach(item.get("attach_to"), f"{path}.attach_to", colliders, body_count))


def depth_camera_spec(c: Any, path: str) -> DepthCameraSpec:
    c = mapping(c, path, _CAMERA, {"width", "height", "horizontal_fov"})
    width = integer(c["width"], f"{path}.width", lo=2, hi=8192)
    height = integer(c["height"], f"{path}.height", lo=2, hi=8192)
    if width * height > MAX_PIXELS:
        fail(path, f"{width}x{height} pixels, more than {MAX_PIXELS:,}")
    fov = c["horizontal_fov"]
    if isinstance(fov, (int, float)) and 2 * math.pi < fov <= 170:
        fail(f"{path}.horizontal_fov", f"is in radians (1 to 170 degrees: {FOV.lo:.5g} .. {FOV.hi:.5g}), "
             f"got {fov:g}: {fov:g} degrees is {math.radians(fov):.4g}")
    fov = ranged(fov, f"{path}.horizontal_fov", FOV)
    near = ranged(c.get("near", 0.01), f"{path}.near", DISTANCE)
    far = ranged(c.get("far", 100.0), f"{path}.far", DISTANCE)
    if far <= near:
        fail(f"{path}.far", f"must be more than near ({near:g} m), got {far:g}")
    return DepthCameraSpec(width, height, fov, near, far)


def height_map_spec(h: Any, path: str) -> HeightMapSpec:
    h = mapping(h, path, _HEIGHT, {"lower", "upper", "resolution"})
    lower = vector(h["lower"], f"{path}.lower", limits.COORDINATE, n=2)
    upper = vector(h["upper"], f"{path}.upper", limits.COORDINATE, n=2)
    res = ranged(h["resolution"], f"{path}.resolution", DISTANCE)
    for k, axis in enumerate("xy"):
        if upper[k] <= lower[k]:
            fail(f"{path}.upper[{k}]", f"must be more than lower's {axis} ({lower[k]:g}), got {upper[k]:g}")
    with np.errstate(over="ignore"):
        span = (upper - lower) / res
    if not np.all(np.isfinite(span)) or float(np.prod(span)) > 2 * MAX_PIXELS:
        fail(f"{path}.resolution", f"{res:g} m makes more than {MAX_PIXELS:,} cells")
    cells = tuple(int(math.ceil(s - 1e-6)) for s in span)  # a whole last cell; no sliver of rounding past upper
    if cells[0] * cells[1] > MAX_PIXELS:
        fail(f"{path}.resolution", f"{cells[0]}x{cells[1]} cells, more than {MAX_PIXELS:,}")
    floor = ranged(h.get("floor", 0.0), f"{path}.floor", limits.COORDINATE)
    return HeightMapSpec(frozen(lower), res, cells, floor)


def _attach(v: Any, path: str, colliders: set, body_count: int) -> str | int | None:
    if v is None:
        return None
    if isinstance(v, str):
        if v not in colliders:
            fail(path, f"no collider named {v!r} (colliders: {', '.join(sorted(colliders)) or 'none'})")
        return v
    if isinstance(v, dict):
        v = mapping(v, path, {"body"}, {"body"})
        if body_count == 0:
            fail(f"{path}.body", "the scene has no bodies")
        return integer(v["body"], f"{path}.body", lo=0, hi=None if body_count is None else body_count - 1)
    fail(path, f"must be a collider's name or {{body: INDEX}}, got {quote(v)}")
