"""geometry_msgs/PoseStamped CDR bytes (a client's control_sphere/pose) -> stamp, frame, position."""
from __future__ import annotations

import struct

import numpy as np


def decode_pose_stamped(data: bytes) -> tuple[float, str, np.ndarray]:
    """(stamp s, frame_id, position (3,)); ValueError when the bytes are not a PoseStamped."""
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
    return sec + 1e-9 * nanosec, frame_id, np.array(pose[:3])
