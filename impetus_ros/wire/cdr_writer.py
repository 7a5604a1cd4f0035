"""A little-endian XCDR1 writer, as Fast DDS writes ROS 2 messages.

A 4-byte encapsulation header, then every primitive aligned to its size counted from the end of
that header. Alignment padding is zero here (rclpy leaves stale buffer bytes there), and each
padding run is recorded so tests can compare data bytes exactly.
"""
from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION_CDR_LE = b"\x00\x01\x00\x00"


class CdrWriter:
    """Appends aligned primitives; alignment counts from the end of the encapsulation header."""

    def __init__(self):
        self.parts: list[bytes] = [ENCAPSULATION_CDR_LE]
        self.size = 0  # bytes after the header
        self.padding: list[tuple[int, int]] = []  # (offset, length) of alignment padding

    @property
    def length(self) -> int:
        """Bytes written so far, the encapsulation header included."""
        return 4 + self.size

    def align(self, n: int):
        pad = -self.size % n
        if pad:
            self.padding.append((4 + self.size, pad))
            self.parts.append(b"\x00" * pad)
            self.size += pad

    def raw(self, data: bytes, align: int):
        self.align(align)
        self.parts.append(data)
        self.size += len(data)

    def i32(self, v: int):
        self.raw(struct.pack("<i", v), 4)

    def u32(self, v: int):
        self.raw(struct.pack("<I", v), 4)

    def u8(self, v: int):
        self.raw(struct.pack("<B", v), 1)

    def boolean(self, v: bool):
        self.raw(b"\x01" if v else b"\x00", 1)

    def f64s(self, *vals: float):
        self.raw(struct.pack(f"<{len(vals)}d", *vals), 8)

    def f32s(self, *vals: float):
        self.raw(struct.pack(f"<{len(vals)}f", *vals), 4)

    def string(self, s: str):
        b = s.encode("utf-8")
        self.u32(len(b) + 1)
        self.raw(b + b"\x00", 1)

    def array(self, a: np.ndarray, align: int):
        """A packed block of primitives (already in wire order, little-endian)."""
        if a.size:
            self.raw(a.tobytes(), align)

    def header(self, sec: int, nanosec: int, frame_id: str):
        self.i32(sec)
        self.u32(nanosec)
        self.string(frame_id)

    def getvalue(self) -> bytes:
        return b"".join(self.parts)
