"""geometry_msgs/PoseStamped CDR bytes (a client's control_sphere/pose or colliders/<name>/pose)
-> stamp, frame, position, orientation."""
from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np


class StampedPose(NamedTuple):
    stamp: float          # header stamp, s
    frame_id: str
    position: np.ndarray  # (3,)
    orientation: np.ndarray  # (4,) x y z w, as sent (the gate checks it)


def decode_pose_stamped(data: bytes) -> StampedPose:
    """ValueError when the bytes are not a PoseStamped."""
    if len(data) < 4 or data[1] != 1:
        raise ValueError("not little-endian CDR (encapsulation header)")
    buf = memoryview(data)[4:]
    try:
        sec, nanosec, slen = struct.unpack_from("<iII", buf, 0)
        if slen == 0 or 12 + slen > len(buf):
            raise ValueError("PoseStamped: frame_id runs past the end")
        frame_id = bytes(buf[12:12 + slen - 1]).decode("utf-8", "replace")
        off = 12 + slen
        off += -off % 8
        pose = struct.unpack_from("<7d", buf, off)
    except struct.error:
        raise ValueError("PoseStamped cut short") from None
    return StampedPose(sec + 1e-9 * nanosec, frame_id, np.array(pose[:3]), np.array(pose[3:]))
