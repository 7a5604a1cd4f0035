"""A pinhole depth camera: each pixel's distance along the optical axis to the first surface its ray
meets (32FC1, metres; NaN outside near .. far or where nothing is), rendered on the world's
device. Pixel (u, v) is column u, row v; its ray goes through ((u - cx) / f, (v - cy) / f, 1) in the
optical frame, so K = [[f, 0, cx], [0, f, cy], [0, 0, 1]] projects a point back onto it."""
from __future__ import annotations

import numpy as np
import warp as wp

from impetus_ros.physics.scene.sensors import DepthCameraSpec

from .geometry import WorldGeometry
from .kernels import depth_pixels, depth_points
from .poses import optical_frame


class DepthCamera:
    def __init__(self, spec: DepthCameraSpec, device):
        self.spec = spec
        self.image = wp.zeros((spec.height, spec.width), dtype=float, device=device)
        self.points = wp.zeros((spec.height, spec.width), dtype=wp.vec3, device=device)

    def render(self, geometry: WorldGeometry, position, orientation) -> wp.array:
        """The depth image (H, W) on the device of the camera body at (position, orientation x y
        z w); overwritten by the next render."""
        spec, g = self.spec, geometry.current()
        eye, rot = optical_frame(position, orientation)
        wp.launch(depth_pixels, dim=(spec.height, spec.width), device=g.device, inputs=[
            g.spheres, g.solids, g.meshes, g.planes, wp.vec3(*eye), wp.mat33(*rot.astype(np.float32).ravel()),
            *self._pinhole(), spec.near, spec.far, self.image])
        return self.image

    def unproject(self) -> wp.array:
        """The last render's points (H, W) of vec3 in the optical frame, NaN where a pixel has no
        return; overwritten by the next call."""
        wp.launch(depth_points, dim=(self.spec.height, self.spec.width), device=self.image.device,
                  inputs=[self.image, *self._pinhole(), self.points])
        return self.points

    def _pinhole(self) -> tuple[float, float, float]:
        """(f, cx, cy) of K, as the kernels take them."""
        k = self.spec.intrinsics()
        return float(k[0, 0]), float(k[0, 2]), float(k[1, 2])
