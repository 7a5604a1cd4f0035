"""geometry_msgs/PoseArray split as the device encoder writes it: a prefix built on the host
(header, the pose count, alignment to 8), then N rows of 7 float64 (position x y z, orientation x
y z w), nothing after. The same bytes as ``impetus_ros.ros.cdr.pose_array``."""
from __future__ import annotations

from .cdr_writer import CdrWriter

COLUMNS = 7
SUFFIX = b""


def prefix(stamp: tuple[int, int], frame_id: str, n: int) -> CdrWriter:
    w = CdrWriter()
    w.header(*stamp, frame_id)
    w.u32(n)
    if n:
        w.align(8)  # the first double; rclpy writes no padding when the sequence is empty
    return w
