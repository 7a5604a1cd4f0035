"""geometry_msgs/PoseArray as CDR bytes: a prefix (header, the pose count, alignment to 8), then N
rows of 7 float64 (position x y z, orientation x y z w), nothing after. The device encoder writes
the rows with a kernel after ``prefix``; ``pose_array`` writes the whole message with numpy, and
``decode_pose_array`` reads it back."""
from __future__ import annotations

import struct

import numpy as np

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


def pose_array(stamp: tuple[int, int], frame_id: str, positions: np.ndarray,
               orientations: np.ndarray) -> bytes:
    """positions (N,3), orientations (N,4 xyzw)."""
    return pose_array_writer(stamp, frame_id, positions, orientations).getvalue()


def pose_array_writer(stamp, frame_id, positions, orientations) -> CdrWriter:
    n = len(positions)
    w = CdrWriter()
    w.header(*stamp, frame_id)
    w.u32(n)
    block = np.empty((n, COLUMNS), dtype="<f8")  # Pose = Point(x y z) + Quaternion(x y z w)
    block[:, :3] = positions
    block[:, 3:] = orientations
    w.array(block, 8)
    return w


def decode_pose_array(data: bytes):
    """((sec, nanosec), frame_id, positions (N,3), orientations (N,4)), views into ``data``."""
    buf = memoryview(data)[4:]  # alignment counts from after the encapsulation header
    sec, nanosec, slen = struct.unpack_from("<iII", buf, 0)
    frame_id = bytes(buf[12:12 + slen - 1]).decode("utf-8")
    off = 12 + slen
    off += -off % 4
    (n,) = struct.unpack_from("<I", buf, off)
    off += 4
    off += -off % 8 if n else 0
    block = np.frombuffer(buf, dtype="<f8", count=COLUMNS * n, offset=off).reshape(n, COLUMNS)
    return (sec, nanosec), frame_id, block[:, :3], block[:, 3:]
