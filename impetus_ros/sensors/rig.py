"""A world's sensors: the scene's, each with its renderer, where each one is now (its attach_to
collider or body moving it), and one WorldGeometry they all render from."""
from __future__ import annotations

import numpy as np
import warp as wp

from impetus_ros.physics.scene.sensors import SensorSpec

from .depth_camera import DepthCamera
from .geometry import WorldGeometry
from .height_map import HeightMap
from .poses import placed


class SensorRig:
    def __init__(self, world, specs: tuple[SensorSpec, ...]):
        self.world = world
        self.geometry = WorldGeometry(world)
        self.specs = {s.name: s for s in specs}
        self._renderers = {s.name: (DepthCamera(s.params, world.device) if s.kind == "depth_camera"
                                    else HeightMap(s.params, world.device)) for s in specs}

    @property
    def names(self) -> list[str]:
        return list(self.specs)

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, orientation x y z w) of camera ``name``'s body frame in the world now."""
        s = self.specs[name]
        if s.attach_to is None:
            return np.asarray(s.position, float), np.asarray(s.orientation, float)
        if isinstance(s.attach_to, str):
            parent = self.world.collider_pose(s.attach_to)
        else:  # a body: its centre of mass, the axes of its scene frame
            b = self.world.body_state()
            parent = (b["position"][s.attach_to].astype(float), b["orientation"][s.attach_to].astype(float))
        return placed(*parent, s.position, s.orientation)

    def render(self, name: str) -> wp.array:
        """Sensor ``name``'s image now, on the world's device (overwritten by its next render)."""
        r = self._renderers[name]
        if isinstance(r, DepthCamera):
            return r.render(self.geometry, *self.pose(name))
        return r.render(self.geometry)

    def points(self, name: str) -> wp.array:
        """Depth camera ``name``'s last render as points (H, W) of vec3 in its optical frame."""
        return self._renderers[name].unproject()
