"""Read the shapes a render needs out of visualization_msgs/MarkerArray CDR bytes with numpy: each
marker's stamp, ns, id, type, action, pose, scale and colour, and the points of every list but the
particles' (a rigid body's spheres). The particles' point list and every colour list are skipped
over (only their length is kept), so a SPHERE_LIST of a million particles costs nothing to read."""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np


@dataclass
class MarkerShape:
    stamp: float          # header stamp, s
    ns: str
    id: int
    type: int
    action: int
    pose: np.ndarray      # (7,) x y z qx qy qz qw
    scale: np.ndarray     # (3,)
    color: np.ndarray     # (4,) RGBA
    points: int           # length of the points list
    point_list: np.ndarray | None = None  # (points, 3) float64, None where skipped


SKIPPED_POINTS = ("particles",)  # namespaces whose point lists are too big to be worth reading


class _Cursor:
    """Offsets count from the end of the 4-byte encapsulation header (XCDR1 alignment)."""

    def __init__(self, data: bytes):
        if len(data) < 4 or data[1] != 1:
            raise ValueError("not little-endian CDR (encapsulation header)")
        self.buf = memoryview(data)[4:]
        self.off = 0

    def align(self, n: int):
        self.off += -self.off % n

    def take(self, fmt: str, size: int, align: int):
        self.align(align)
        vals = struct.unpack_from(fmt, self.buf, self.off)
        self.off += size
        return vals

    def u32(self) -> int:
        return self.take("<I", 4, 4)[0]

    def i32(self) -> int:
        return self.take("<i", 4, 4)[0]

    def string(self) -> str:
        n = self.u32()
        s = bytes(self.buf[self.off:self.off + n])
        if n == 0 or len(s) != n:
            raise ValueError("string runs past the end of the message")
        self.off += n
        return s[:-1].decode("utf-8", "replace")

    def skip_sequence(self, item_size: int, align: int) -> int:
        n = self.u32()
        if n:
            self.align(align)
            self.off += n * item_size
            if self.off > len(self.buf):
                raise ValueError("sequence runs past the end of the message")
        return n

    def floats(self, fmt: str, count: int, size: int) -> np.ndarray:
        return np.array(self.take(f"<{count}{fmt}", count * size, size))

    def points(self) -> np.ndarray:
        """A geometry_msgs/Point[] as (N, 3) float64."""
        n = self.u32()
        if not n:
            return np.zeros((0, 3))
        self.align(8)
        end = self.off + 24 * n
        if end > len(self.buf):
            raise ValueError("sequence runs past the end of the message")
        out = np.frombuffer(self.buf[self.off:end], "<f8").reshape(n, 3).copy()
        self.off = end
        return out


def decode_marker_array(data: bytes) -> list[MarkerShape]:
    """ValueError when the bytes are not a MarkerArray (cut short, wrong encoding)."""
    c = _Cursor(data)
    out = []
    try:
        for _ in range(c.u32()):
            sec, nanosec = c.i32(), c.u32()         # header
            c.string()
            ns = c.string()
            mid, mtype, action = c.i32(), c.i32(), c.i32()
            pose = c.floats("d", 7, 8)
            scale = c.floats("d", 3, 8)
            color = c.floats("f", 4, 4)
            c.i32(), c.u32()                        # lifetime
            c.take("<B", 1, 1)                      # frame_locked
            if ns in SKIPPED_POINTS:
                point_list, points = None, c.skip_sequence(24, 8)  # geometry_msgs/Point[]
            else:
                point_list = c.points()
                points = len(point_list)
            c.skip_sequence(16, 4)                  # std_msgs/ColorRGBA[]
            c.string()                              # texture_resource
            c.i32(), c.u32(), c.string(), c.string()  # texture: header, format
            c.skip_sequence(1, 1)                   # texture data
            c.skip_sequence(8, 4)                   # uv_coordinates
            c.string(), c.string(), c.string()      # text, mesh_resource, mesh_file.filename
            c.skip_sequence(1, 1)                   # mesh_file.data
            c.take("<B", 1, 1)                      # mesh_use_embedded_materials
            out.append(MarkerShape(sec + 1e-9 * nanosec, ns, mid, mtype, action, pose, scale,
                                   color, points, point_list))
    except struct.error:
        raise ValueError("MarkerArray cut short") from None
    return out


def marker_array_stamp(data: bytes) -> float | None:
    """The first marker's header stamp (s) without reading the rest; None for an empty array."""
    c = _Cursor(data)
    try:
        if c.u32() == 0:
            return None
        sec, nanosec = c.i32(), c.u32()
    except struct.error:
        raise ValueError("MarkerArray cut short") from None
    return sec + 1e-9 * nanosec
