"""numpy-built CDR bytes for the node's two big messages: PoseArray and MarkerArray.

rclpy can publish pre-serialized bytes (``publisher.publish(bytes)``). Building a PoseArray of 1M
Pose objects in Python takes seconds; writing the same CDR bytes with numpy takes milliseconds.
Layout: little-endian XCDR1 as Fast DDS writes it (4-byte encapsulation header, then every
primitive aligned to its size relative to the end of that header). Byte-identical to
``rclpy.serialization.serialize_message`` in every data byte; alignment padding is zero here,
while rclpy leaves whatever was in its buffer there (seen: stray bytes after a short string),
so test/test_cdr.py compares data bytes exactly and checks that the differences lie in padding.
"""
from __future__ import annotations

import struct

import numpy as np

from impetus_ros.wire.cdr_writer import CdrWriter

# visualization_msgs/Marker constants
SPHERE, CUBE, SPHERE_LIST = 2, 1, 7
ADD, DELETEALL = 0, 3


def split_stamp(t: float) -> tuple[int, int]:
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def pose_array(stamp: tuple[int, int], frame_id: str, positions: np.ndarray,
               orientations: np.ndarray) -> bytes:
    """geometry_msgs/PoseArray: positions (N,3), orientations (N,4 xyzw)."""
    return pose_array_writer(stamp, frame_id, positions, orientations).getvalue()


def pose_array_writer(stamp, frame_id, positions, orientations) -> CdrWriter:
    n = len(positions)
    w = CdrWriter()
    w.header(*stamp, frame_id)
    w.u32(n)
    block = np.empty((n, 7), dtype="<f8")  # Pose = Point(x y z) + Quaternion(x y z w)
    block[:, :3] = positions
    block[:, 3:] = orientations
    w.array(block, 8)
    return w


def _marker(w: CdrWriter, stamp, frame_id: str, ns: str, mid: int, mtype: int, action: int,
            pose=(0, 0, 0, 0, 0, 0, 1), scale=(0, 0, 0), color=(0, 0, 0, 0),
            points: np.ndarray | None = None, colors: np.ndarray | None = None):
    w.header(*stamp, frame_id)
    w.string(ns)
    w.i32(mid)
    w.i32(mtype)
    w.i32(action)
    w.f64s(*pose)
    w.f64s(*scale)
    w.f32s(*color)
    w.i32(0)  # lifetime 0: forever (replaced by the next DELETEALL)
    w.u32(0)
    w.boolean(False)  # frame_locked
    for seq, dtype, align in ((points, "<f8", 8), (colors, "<f4", 4)):
        count = 0 if seq is None else len(seq)
        w.u32(count)
        if count:
            w.array(np.ascontiguousarray(seq, dtype=dtype), align)
    w.string("")  # texture_resource
    w.header(0, 0, "")  # texture: sensor_msgs/CompressedImage header, format, data
    w.string("")
    w.u32(0)
    w.u32(0)  # uv_coordinates
    w.string("")  # text
    w.string("")  # mesh_resource
    w.string("")  # mesh_file.filename
    w.u32(0)  # mesh_file.data
    w.boolean(False)  # mesh_use_embedded_materials


def marker_array(stamp: tuple[int, int], frame_id: str, positions: np.ndarray, diameter: float,
                 colors: np.ndarray, ball: tuple[np.ndarray, float] | None,
                 planes: np.ndarray, plane_size: float = 2.0, bodies=(), colliders=()) -> bytes:
    return marker_array_writer(stamp, frame_id, positions, diameter, colors, ball, planes,
                               plane_size, bodies, colliders).getvalue()


def marker_array_writer(stamp, frame_id, positions, diameter, colors, ball, planes,
                        plane_size: float = 2.0, bodies=(), colliders=()) -> CdrWriter:
    """DELETEALL, one SPHERE_LIST of the particles (per-particle RGBA), the rigid bodies (namespace
    "bodies", id = body index; body_markers.BodyMarker each), the control sphere (SPHERE), one
    thin CUBE per plane (centred at the plane's point nearest the origin), the colliders
    (namespace "colliders": (collider index, BodyMarker) pairs; a capsule is three markers, ids
    index * 3 + k)."""
    markers = 2 + len(bodies) + (ball is not None) + len(planes) + len(colliders)
    w = CdrWriter()
    w.u32(markers)
    _marker(w, stamp, frame_id, "", 0, 0, DELETEALL)
    _marker(w, stamp, frame_id, "particles", 0, SPHERE_LIST, ADD,
            scale=(diameter, diameter, diameter), points=positions, colors=colors)
    for i, b in enumerate(bodies):
        _marker(w, stamp, frame_id, "bodies", i, b.mtype, ADD, pose=b.pose, scale=b.scale,
                color=b.color, points=b.points)
    if ball is not None:
        (bx, by, bz), r = ball
        _marker(w, stamp, frame_id, "control_sphere", 0, SPHERE, ADD, pose=(bx, by, bz, 0, 0, 0, 1),
                scale=(2 * r, 2 * r, 2 * r), color=(1.0, 0.4, 0.1, 0.8))
    for i, (nx, ny, nz, d) in enumerate(planes):
        centre = -d * np.array([nx, ny, nz])
        q = quat_z_to(np.array([nx, ny, nz]))
        _marker(w, stamp, frame_id, "planes", i, CUBE, ADD, pose=(*centre, *q),
                scale=(plane_size, plane_size, 0.002), color=(0.6, 0.6, 0.65, 0.25))
    seen: dict[int, int] = {}
    for index, m in colliders:
        k = seen[index] = seen.get(index, -1) + 1
        _marker(w, stamp, frame_id, "colliders", 3 * index + k, m.mtype, ADD, pose=m.pose,
                scale=m.scale, color=m.color, points=m.points)
    return w


def quat_z_to(n: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x y z w) rotating +z onto unit vector n."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    if c < -1.0 + 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    axis = np.cross(z, n)
    q = np.array([*axis, 1.0 + c])
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in q)


def speed_colors(speed: np.ndarray, vmax: float = 1.0) -> np.ndarray:
    """Blue (at rest) to red (>= vmax), opaque: (N,4) float32 RGBA."""
    t = np.clip(speed / vmax, 0.0, 1.0).astype(np.float32)
    rgba = np.empty((len(t), 4), dtype=np.float32)
    rgba[:, 0] = t
    rgba[:, 1] = 0.3 * (1.0 - np.abs(2.0 * t - 1.0))
    rgba[:, 2] = 1.0 - t
    rgba[:, 3] = 1.0
    return rgba


def decode_pose_array(data: bytes):
    """Inverse of pose_array with numpy: ((sec, nanosec), frame_id, positions, orientations)."""
    buf = memoryview(data)[4:]  # alignment counts from after the encapsulation header
    sec, nanosec, slen = struct.unpack_from("<iII", buf, 0)
    frame_id = bytes(buf[12:12 + slen - 1]).decode("utf-8")
    off = 12 + slen
    off += -off % 4
    (n,) = struct.unpack_from("<I", buf, off)
    off += 4
    off += -off % 8 if n else 0
    block = np.frombuffer(buf, dtype="<f8", count=7 * n, offset=off).reshape(n, 7)
    return (sec, nanosec), frame_id, block[:, :3], block[:, 3:]
