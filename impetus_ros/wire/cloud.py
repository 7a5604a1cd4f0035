"""sensor_msgs/PointCloud2 of the particles: one point per particle, x y z speed [radius] float32.

Height 1 (an unordered cloud), width N, little-endian, is_dense true (the physics never publishes
a non-finite point: a non-finite state stops the simulation). point_step is 4 bytes per field and
row_step = point_step * width, as the message's rules ask. The bytes equal
``rclpy.serialization.serialize_message`` of the same message in every data byte.

The message splits into a prefix (header, layout and the data length: built on the host, it
depends only on the stamp, frame_id, N and the fields), the point block (N * point_step bytes, the
part a device kernel can write) and a one-byte suffix (is_dense). The device encoder uses the
same prefix and suffix as ``point_cloud2`` here.
"""
from __future__ import annotations

import numpy as np

from .cdr_writer import CdrWriter

FLOAT32 = 7  # sensor_msgs/PointField.FLOAT32
FIELDS = ("x", "y", "z", "speed")
RADIUS_FIELD = "radius"
SUFFIX = b"\x01"  # is_dense: true


def fields(with_radius: bool) -> tuple[str, ...]:
    return FIELDS + ((RADIUS_FIELD,) if with_radius else ())


def point_step(with_radius: bool) -> int:
    return 4 * len(fields(with_radius))


def layout_prefix(stamp: tuple[int, int], frame_id: str, height: int, width: int,
                  names: tuple[str, ...]) -> CdrWriter:
    """Everything before the point bytes of a height x width cloud of float32 fields ``names``
    (offsets 4 i, point_step 4 len(names)), the encapsulation header and data's length included."""
    step = 4 * len(names)
    w = CdrWriter()
    w.header(*stamp, frame_id)
    w.u32(height)
    w.u32(width)
    w.u32(len(names))
    for i, name in enumerate(names):  # PointField: name, offset, datatype, count
        w.string(name)
        w.u32(4 * i)
        w.u8(FLOAT32)
        w.u32(1)
    w.boolean(False)  # is_bigendian
    w.u32(step)  # point_step
    w.u32(step * width)  # row_step
    w.u32(step * width * height)  # data: uint8[] length, then the bytes (alignment 1)
    return w


def prefix(stamp: tuple[int, int], frame_id: str, n: int, with_radius: bool) -> CdrWriter:
    """Everything before the particles' point bytes (height 1, width n)."""
    return layout_prefix(stamp, frame_id, 1, n, fields(with_radius))


def _checked(positions, speed, radius):
    x = np.asarray(positions)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"point_cloud2: positions must have shape (N, 3), got {x.shape}")
    n = len(x)
    s = np.asarray(speed)
    if s.shape != (n,):
        raise ValueError(f"point_cloud2: speed must have shape ({n},) like positions, got {s.shape}")
    r = None if radius is None else np.asarray(radius)
    if r is not None and r.shape != (n,):
        raise ValueError(f"point_cloud2: radius must have shape ({n},) like positions, got {r.shape}")
    return x, s, r


def _checked_stamp(stamp, frame_id):
    sec, nanosec = stamp
    if not (-2**31 <= sec < 2**31 and 0 <= nanosec < 10**9):
        raise ValueError(f"point_cloud2: stamp must be (int32 sec, nanosec in [0, 1e9)), got {stamp!r}")
    if not isinstance(frame_id, str):
        raise ValueError(f"point_cloud2: frame_id must be a str, got {type(frame_id).__name__}")


def point_cloud2(stamp: tuple[int, int], frame_id: str, positions: np.ndarray, speed: np.ndarray,
                 radius: np.ndarray | None = None) -> bytes:
    """The full CDR message (encapsulation header first) of a PointCloud2 with fields x y z speed
    (and radius when given), float32, one point per row of ``positions``."""
    _checked_stamp(stamp, frame_id)
    x, s, r = _checked(positions, speed, radius)
    n, with_radius = len(x), r is not None
    head = prefix((int(stamp[0]), int(stamp[1])), frame_id, n, with_radius).getvalue()
    step = point_step(with_radius)
    out = np.empty(len(head) + n * step + len(SUFFIX), dtype=np.uint8)
    out[:len(head)] = np.frombuffer(head, np.uint8)
    # the point bytes start 4-aligned (after data's uint32 length): a float32 view is aligned
    block = out[len(head):len(head) + n * step].view("<f4").reshape(n, step // 4)
    block[:, :3] = x
    block[:, 3] = s
    if r is not None:
        block[:, 4] = r
    out[-1] = SUFFIX[0]
    return out.tobytes()


def decode(data: bytes):
    """Inverse for this layout: ((sec, nanosec), frame_id, {field: (N,) float32 array})."""
    import struct
    buf = memoryview(data)[4:]
    sec, nanosec, slen = struct.unpack_from("<iII", buf, 0)
    frame_id = bytes(buf[12:12 + slen - 1]).decode("utf-8")
    off = 12 + slen
    off += -off % 4
    height, width, nfields = struct.unpack_from("<III", buf, off)
    off += 12
    names, offsets = [], []
    for _ in range(nfields):
        (ln,) = struct.unpack_from("<I", buf, off)
        names.append(bytes(buf[off + 4:off + 4 + ln - 1]).decode("utf-8"))
        off += 4 + ln
        off += -off % 4
        (fo,) = struct.unpack_from("<I", buf, off)
        dtype = buf[off + 4]
        off += 5
        off += -off % 4
        (count,) = struct.unpack_from("<I", buf, off)
        off += 4
        if dtype != FLOAT32 or count != 1:
            raise ValueError(f"PointCloud2 field {names[-1]!r}: only FLOAT32 x 1 is read here")
        offsets.append(fo)
    bigendian = buf[off]
    off += 1
    off += -off % 4
    step, row_step, nbytes = struct.unpack_from("<III", buf, off)
    off += 12
    if bigendian or nbytes != step * width * height:
        raise ValueError("PointCloud2: big-endian or inconsistent data length")
    raw = np.frombuffer(buf, np.uint8, count=nbytes, offset=off).reshape(height * width, step)
    cols = {name: raw[:, o:o + 4].copy().view("<f4")[:, 0] for name, o in zip(names, offsets)}
    return (sec, nanosec), frame_id, cols
