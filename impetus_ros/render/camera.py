"""A pinhole camera: where it stands, what it looks at, and how a world point lands on a pixel.

Pixel (0, 0) is the top-left corner's pixel; a pixel's centre is at (x + 0.5, y + 0.5). The field of
view is vertical. `framing` places the camera so a box of the scene fills the picture.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

UP = np.array([0.0, 0.0, 1.0])  # REP-103: z up


@dataclass(frozen=True)
class Camera:
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    width: int
    height: int
    fov_deg: float = 40.0

    def __post_init__(self):
        if not (isinstance(self.width, int) and isinstance(self.height, int)
                and self.width >= 2 and self.height >= 2):
            raise ValueError(f"camera size: width and height must be integers >= 2, "
                             f"got {self.width}x{self.height}")
        if not 1.0 <= self.fov_deg <= 170.0:
            raise ValueError(f"camera fov: must be within 1 .. 170 degrees, got {self.fov_deg:g}")
        eye, target = np.asarray(self.eye, float), np.asarray(self.target, float)
        if not (np.all(np.isfinite(eye)) and np.all(np.isfinite(target))):
            raise ValueError("camera eye and target: must be finite")
        if np.linalg.norm(target - eye) < 1e-9:
            raise ValueError("camera eye and target: must differ")

    @property
    def aspect(self) -> float:
        return self.width / self.height

    @property
    def tan_half_fov(self) -> float:
        return math.tan(math.radians(self.fov_deg) / 2.0)

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up) unit vectors; up is the world's z unless the camera looks along it."""
        forward = np.asarray(self.target, float) - np.asarray(self.eye, float)
        forward /= np.linalg.norm(forward)
        world_up = UP if abs(forward @ UP) < 0.999 else np.array([0.0, 1.0, 0.0])
        right = np.cross(forward, world_up)
        right /= np.linalg.norm(right)
        return forward, right, np.cross(right, forward)

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """World points (N,3) -> (pixel coordinates (N,2) as x, y, depth along the view (N,))."""
        forward, right, up = self.basis()
        rel = np.atleast_2d(np.asarray(points, float)) - np.asarray(self.eye, float)
        depth = rel @ forward
        sx = (rel @ right) / depth / (self.tan_half_fov * self.aspect)
        sy = (rel @ up) / depth / self.tan_half_fov
        px = np.stack([(sx + 1.0) * 0.5 * self.width, (1.0 - sy) * 0.5 * self.height], axis=1)
        return px - 0.5, depth

    def moved(self, **changes) -> "Camera":
        return replace(self, **changes)


def direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector from the target towards the camera: azimuth from +x towards +y, elevation up."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def framing(lower, upper, width: int, height: int, azimuth_deg: float = -60.0,
            elevation_deg: float = 28.0, fov_deg: float = 40.0, distance: float | None = None,
            target=None) -> Camera:
    """A camera looking at the box [lower, upper] from (azimuth, elevation), far enough that the
    box's bounding sphere fits the narrower field of view (unless `distance` is given)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    centre = (lower + upper) / 2.0 if target is None else np.asarray(target, float)
    if distance is None:
        radius = max(0.5 * float(np.linalg.norm(upper - lower)), 1e-3)
        half = math.radians(fov_deg) / 2.0
        narrow = min(half, math.atan(math.tan(half) * width / height))
        distance = radius / math.sin(narrow)
    eye = centre + distance * direction(azimuth_deg, elevation_deg)
    return Camera(tuple(eye), tuple(centre), width, height, fov_deg)
