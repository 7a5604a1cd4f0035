"""visualization_msgs/MarkerArray as CDR bytes, built with numpy: DELETEALL, one SPHERE_LIST of the
particles (one colour each), then one marker per ShapeMarker, in the order given.

rclpy can publish pre-serialized bytes (``publisher.publish(bytes)``): a SPHERE_LIST of many
thousand points costs milliseconds here, seconds as Marker objects. Layout: little-endian XCDR1
as Fast DDS writes it. Byte-identical to ``rclpy.serialization.serialize_message`` in every data
byte; padding is zero here (see cdr_writer.py), which test/test_cdr.py checks.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cdr_writer import CdrWriter
from .marker_types import ADD, CUBE, DELETEALL, SPHERE_LIST

PLANE_COLOUR = (0.6, 0.6, 0.65, 0.25)
PLANE_THICKNESS = 0.002  # m: a plane is drawn as a thin CUBE


@dataclass
class ShapeMarker:
    """One marker besides the particles' list: its namespace and id, a marker type
    (marker_types.MarkerType), pose x y z qx qy qz qw, scale, colour r g b a, and the points of a
    list type (world frame for a SPHERE_LIST, the marker's frame for a TRIANGLE_LIST)."""
    ns: str
    id: int
    mtype: int
    pose: tuple
    scale: tuple
    color: tuple
    points: np.ndarray | None = None


def write_marker(w: CdrWriter, stamp, frame_id: str, ns: str, mid: int, mtype: int, action: int,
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
                 colors: np.ndarray, shapes=()) -> bytes:
    return marker_array_writer(stamp, frame_id, positions, diameter, colors, shapes).getvalue()


def marker_array_writer(stamp, frame_id, positions, diameter, colors, shapes=()) -> CdrWriter:
    """DELETEALL, the particles' SPHERE_LIST (namespace "particles", per-particle RGBA), then each
    of ``shapes`` (ShapeMarker)."""
    w = CdrWriter()
    w.u32(2 + len(shapes))
    write_marker(w, stamp, frame_id, "", 0, 0, DELETEALL)
    write_marker(w, stamp, frame_id, "particles", 0, SPHERE_LIST, ADD,
                 scale=(diameter, diameter, diameter), points=positions, colors=colors)
    for m in shapes:
        write_marker(w, stamp, frame_id, m.ns, m.id, m.mtype, ADD, pose=m.pose, scale=m.scale,
                     color=m.color, points=m.points)
    return w


def plane_markers(planes: np.ndarray, size: float = 2.0) -> list[ShapeMarker]:
    """One thin CUBE per plane (n x y z, offset) of ``size`` on a side, centred at the plane's point
    nearest the origin (namespace "planes", id = plane index)."""
    out = []
    for i, (nx, ny, nz, d) in enumerate(planes):
        centre = -d * np.array([nx, ny, nz])
        q = quat_z_to(np.array([nx, ny, nz]))
        out.append(ShapeMarker("planes", i, CUBE, (*centre, *q), (size, size, PLANE_THICKNESS),
                               PLANE_COLOUR))
    return out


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
    """Blue (at rest) to red (>= vmax), opaque: (N,4) float32 RGBA (kernels.marker_rows writes the
    same ramp on the device)."""
    t = np.clip(speed / vmax, 0.0, 1.0).astype(np.float32)
    rgba = np.empty((len(t), 4), dtype=np.float32)
    rgba[:, 0] = t
    rgba[:, 1] = 0.3 * (1.0 - np.abs(2.0 * t - 1.0))
    rgba[:, 2] = 1.0 - t
    rgba[:, 3] = 1.0
    return rgba
