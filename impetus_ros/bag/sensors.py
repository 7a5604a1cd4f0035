"""The sensors of a recorded run read back: every depth image and height map on sensors/<name>/
depth|height and every depth camera's organized cloud on sensors/<name>/points as numpy arrays
with their simulation times, and ``impetus-bag sensors`` writing each topic's frames to an .npz
with the geometry to use them (frame_id; a camera's K from its camera_info, a height map's
resolution and lower corner from its info) and an image's last frame to a PNG.""" 
from __future__ import annotations

from pathlib import Path

import numpy as np

from impetus_ros.wire.cloud import FLOAT32
from impetus_ros.wire.image import decode_32fc1
from impetus_ros.wire.stamp import stamp_of

from . import BagError
from .export_files import check_export, written
from .reader import TYPESTORE, opened

IMAGE = "sensor_msgs/msg/Image"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
KINDS = {"depth": IMAGE, "height": IMAGE, "points": POINT_CLOUD2}
GEOMETRY = {"camera_info": "sensor_msgs/msg/CameraInfo", "info": "nav_msgs/msg/MapMetaData"}


def sensor_topics(reader) -> list[str]:
    """The sensors' topics in the bag: /sensors/<name>/depth, /height or /points."""
    return sorted({c.topic for c in reader.connections if c.topic.startswith("/sensors/")
                   and KINDS.get(c.topic.rsplit("/", 1)[-1]) == c.msgtype})


def organized_points(msg) -> np.ndarray:
    """(height, width, 3) float32 x y z of a decoded organized PointCloud2 of fields x y z."""
    offsets = {f.name: f.offset for f in msg.fields if f.datatype == FLOAT32 and f.count == 1}
    if msg.is_bigendian or any(offsets.get(k) != 4 * i for i, k in enumerate("xyz")):
        raise ValueError("sensor cloud: only little-endian float32 x y z at offsets 0 4 8 is read here")
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.row_step)
    cells = rows[:, :msg.point_step * msg.width].reshape(msg.height, msg.width, msg.point_step)
    return cells[..., :12].copy().view("<f4").reshape(msg.height, msg.width, 3)


def read_sensors(bag: Path, notes: list | None = None) -> dict[str, tuple[np.ndarray, np.ndarray, dict]]:
    """topic: (simulation times (F,), frames, geometry) of every sensor topic: frames (F, H, W)
    float32 for an image, (F, H, W, 3) for a camera's points; geometry holds frame_id and, where
    the bag has them, a camera's K (3, 3) from sensors/<name>/camera_info or a height map's
    resolution and lower corner (x, y) from sensors/<name>/info (their last message). A topic
    whose frames change shape is left out (a line in ``notes`` says so); a message that cannot
    be read as its kind is a BagError naming the topic."""
    out = {}
    with opened(bag) as r:
        geometry = sensor_geometry(r)
        for topic in sensor_topics(r):
            times, frames, frame_id = [], [], ""
            kind = KINDS[topic.rsplit("/", 1)[-1]]
            conns = [c for c in r.connections if c.topic == topic and c.msgtype == kind]
            for c, _, raw in r.messages(connections=conns):
                msg = TYPESTORE.deserialize_cdr(raw, c.msgtype)
                times.append(stamp_of(msg.header.stamp.sec, msg.header.stamp.nanosec))
                try:
                    frames.append(organized_points(msg) if kind == POINT_CLOUD2 else decode_32fc1(msg))
                except ValueError as exc:  # a layout this reader does not take, or data cut short
                    raise BagError(f"{bag}: {topic} at t = {times[-1]:.6g} s cannot be read ({exc})") from None
                frame_id = msg.header.frame_id
            shapes = {f.shape for f in frames}
            if len(shapes) == 1:
                name = topic.split("/")[2]
                out[topic] = (np.array(times), np.stack(frames), {"frame_id": frame_id, **geometry.get(name, {})})
            elif len(shapes) > 1 and notes is not None:
                notes.append(f"{topic}: left out, its frames change shape "
                             f"({', '.join('x'.join(map(str, s)) for s in sorted(shapes))})")
    return out


def sensor_geometry(reader) -> dict[str, dict]:
    """{sensor name: {"K": ...} or {"resolution": ..., "lower": ...}} from the last camera_info
    or info message of each sensor in the bag."""
    out = {}
    for c in reader.connections:
        parts = c.topic.split("/")
        if len(parts) != 4 or parts[1] != "sensors" or GEOMETRY.get(parts[3]) != c.msgtype:
            continue
        last = None
        for _, _, raw in reader.messages(connections=[c]):
            last = raw
        if last is None:
            continue
        msg = TYPESTORE.deserialize_cdr(last, c.msgtype)
        if parts[3] == "camera_info":
            out[parts[2]] = {"K": np.asarray(msg.k, dtype=np.float64).reshape(3, 3)}
        else:
            out[parts[2]] = {"resolution": float(msg.resolution),
                             "lower": np.array([msg.origin.position.x, msg.origin.position.y])}
    return out


def export(bag: Path, out_dir: Path | None = None, notes: list | None = None) -> list[Path]:
    """<sensor>_<kind>.npz (times, frames, frame_id and the geometry read_sensors finds) per topic,
    and <sensor>_<kind>.png (the last frame) per image topic; none (and no directory made) where
    the bag has no sensor topic. A line in ``notes`` for each topic with no return in any frame."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir or bag)
    check_export(bag, out_dir, "NPZ and PNG files")
    sensors = read_sensors(bag, notes)
    if sensors:
        out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for topic, (times, frames, geometry) in sensors.items():
        _, _, name, kind = topic.split("/")
        npz, png = out_dir / f"{name}_{kind}.npz", out_dir / f"{name}_{kind}.png"  # a name may hold a dot
        if notes is not None and frames.size and not np.isfinite(frames).any():
            notes.append(f"{topic}: no pixel has a return in any of its {len(frames)} frames (all NaN: "
                         "nothing within near .. far?)")
        with written(npz) as part:
            np.savez_compressed(part, times=times, frames=frames, **geometry)
        files.append(npz)
        if kind == "points":
            continue
        fig, ax = plt.subplots(figsize=(6, 4.5))
        last = frames[-1]
        shown = ax.imshow(last, origin="upper" if kind == "depth" else "lower", cmap="viridis")
        fig.colorbar(shown, ax=ax, label="depth along the optical axis, m" if kind == "depth"
                     else "height, m")
        ax.set_title(f"{topic} at t = {times[-1]:.3f} s ({len(frames)} frames)")
        with written(png) as part:
            fig.savefig(part, dpi=100)
        plt.close(fig)
        files.append(png)
    return files
