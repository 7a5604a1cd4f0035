"""sensor_msgs/PointCloud2 of a depth camera, the way depth_image_proc's point_cloud_xyz lays it
out: organized (height x width, one point per pixel, row-major like the image), fields x y z
float32 in the optical frame, NaN where the pixel has no return, so is_dense is false. The bytes
equal ``rclpy.serialization.serialize_message`` of the same message in every data byte."""
from __future__ import annotations

import numpy as np

from .cloud import layout_prefix

FIELDS = ("x", "y", "z")
SUFFIX = b"\x00"  # is_dense: false (pixels without a return are NaN points)


def depth_points(stamp: tuple[int, int], frame_id: str, points: np.ndarray) -> bytes:
    """The full CDR message of ``points`` (height, width, 3): each pixel's point in metres."""
    a = np.ascontiguousarray(points, dtype="<f4")
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"depth_points: points must have shape (height, width, 3), got {a.shape}")
    head = layout_prefix(stamp, frame_id, a.shape[0], a.shape[1], FIELDS).getvalue()
    return head + a.tobytes() + SUFFIX
