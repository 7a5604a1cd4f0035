"""The sensors' half of the World's public API (World inherits it): depth images and height maps
of the world now, for programs without ROS; rendered on the world's device (impetus_ros.sensors)."""
from __future__ import annotations

import numpy as np

from impetus_ros.sensors.depth_camera import DepthCamera
from impetus_ros.sensors.height_map import HeightMap
from impetus_ros.sensors.rig import SensorRig

from . import api_values, limits
from .scene.sensors import depth_camera_spec, height_map_spec


def as_list(v):
    """An array-like as the list a scene reader takes (numpy scalars as numbers); anything
    else as it is, for the reader to refuse in its words."""
    try:
        return np.asarray(v, dtype=float).tolist() if np.ndim(v) == 1 else v
    except (TypeError, ValueError):
        return v


class SensorsView:
    """Needs ``self.scene``, ``self.device`` and what sensors.geometry reads of a World."""

    @property
    def sensors(self) -> SensorRig:
        """The scene's sensors (scene key ``sensors:``), made on first use."""
        if getattr(self, "_sensor_rig", None) is None:
            self._sensor_rig = SensorRig(self, self.scene.sensors)
        return self._sensor_rig

    def sensor_image(self, name: str) -> np.ndarray:
        """The scene's sensor ``name`` now: a depth image (H, W) or a height map (rows y, columns
        x), float32. KeyError for a name the scene has no sensor of."""
        if not isinstance(name, str) or name not in self.sensors.specs:
            raise KeyError(f"no sensor named {name!r} (sensors: {', '.join(self.sensors.names) or 'none'})")
        return self.sensors.render(name).numpy().copy()

    def sensor_points(self, name: str) -> np.ndarray:
        """Depth camera ``name``'s view now as points (H, W, 3) float32 in its optical frame (z
        forward, x right, y down), NaN where a pixel has no return: the organized cloud its
        ``points`` topic carries. KeyError for a name the scene has no depth camera of."""
        if not isinstance(name, str) or self.sensors.specs.get(name) is None \
                or self.sensors.specs[name].kind != "depth_camera":
            cameras = [n for n, s in self.sensors.specs.items() if s.kind == "depth_camera"]
            raise KeyError(f"no depth camera named {name!r} (depth cameras: {', '.join(cameras) or 'none'})")
        self.sensors.render(name)
        return self.sensors.points(name).numpy().copy()

    def render_depth(self, position, orientation=(0.0, 0.0, 0.0, 1.0), *, width: int = 640,
                     height: int = 480, horizontal_fov: float = 1.047, near: float = 0.01,
                     far: float = 100.0) -> np.ndarray:
        """(height, width) float32 metres along the optical axis from a camera body at
        ``position`` turned by ``orientation`` (x y z w; x forward, z up), NaN where nothing is
        within near .. far. ValueError for a pose that is not finite (or a zero quaternion), a
        SceneError (a ValueError) for a bad size, field of view or range. A camera inside a solid
        or under a plane sees through it: surfaces are met from outside only."""
        position = api_values.vector(position, 3, "render_depth position")
        for i, c in enumerate(position):
            limits.COORDINATE.check(float(c), f"render_depth position[{i}]")
        orientation = api_values.unit_quaternion(orientation, "render_depth orientation")
        spec = depth_camera_spec({"width": width, "height": height, "horizontal_fov": horizontal_fov,
                                  "near": near, "far": far}, "render_depth")
        camera = self._sensor_cache(("depth", spec), lambda: DepthCamera(spec, self.device))
        return camera.render(self.sensors.geometry, position, orientation).numpy().copy()

    def height_map(self, lower, upper, resolution: float, floor: float = 0.0) -> np.ndarray:
        """(rows along y, columns along x) float32: the highest surface z over each cell's centre
        of the grid from ``lower`` (x, y) to ``upper`` at ``resolution``, ``floor`` where there is
        nothing. ValueError (a SceneError) for a bad grid."""
        spec = height_map_spec({"lower": as_list(lower), "upper": as_list(upper),
                                "resolution": resolution, "floor": floor}, "height_map")
        key = ("height", tuple(spec.lower), spec.resolution, spec.cells, spec.floor)
        hmap = self._sensor_cache(key, lambda: HeightMap(spec, self.device))
        return hmap.render(self.sensors.geometry).numpy().copy()

    def _sensor_cache(self, key, make):
        cache = self.__dict__.setdefault("_sensor_renderers", {})
        if key not in cache:
            if len(cache) >= 8:  # a program sweeping sizes keeps the last few
                cache.pop(next(iter(cache)))
            cache[key] = make()
        return cache[key]
