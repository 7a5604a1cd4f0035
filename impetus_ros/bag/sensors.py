"""The sensors of a recorded run read back: every depth image and height map on sensors/<name>/
depth|height and every depth camera's organized cloud on sensors/<name>/points as numpy arrays
with their simulation times, and ``impetus-bag sensors`` writing each topic's frames to an .npz
(and an image's last frame to a PNG)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from impetus_ros.wire.cloud import FLOAT32
from impetus_ros.wire.image import decode_32fc1
from impetus_ros.wire.stamp import stamp_of

from .reader import TYPESTORE, opened

IMAGE = "sensor_msgs/msg/Image"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
KINDS = {"depth": IMAGE, "height": IMAGE, "points": POINT_CLOUD2}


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


def read_sensor_frames(bag: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """topic: (simulation times (F,), frames) of every sensor topic: (F, H, W) float32 for an
    image, (F, H, W, 3) for a camera's points."""
    out = {}
    with opened(bag) as r:
        for topic in sensor_topics(r):
            times, frames = [], []
            conns = [c for c in r.connections if c.topic == topic]
            for c, _, raw in r.messages(connections=conns):
                msg = TYPESTORE.deserialize_cdr(raw, c.msgtype)
                times.append(stamp_of(msg.header.stamp.sec, msg.header.stamp.nanosec))
                frames.append(organized_points(msg) if c.msgtype == POINT_CLOUD2 else decode_32fc1(msg))
            shapes = {f.shape for f in frames}
            if len(shapes) == 1:
                out[topic] = (np.array(times), np.stack(frames))
    return out


def export(bag: Path, out_dir: Path | None = None) -> list[Path]:
    """<sensor>_<kind>.npz (times, frames) per topic, and <sensor>_<kind>.png (the last frame) per
    image topic."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir or bag)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for topic, (times, frames) in read_sensor_frames(bag).items():
        _, _, name, kind = topic.split("/")
        stem = out_dir / f"{name}_{kind}"
        np.savez_compressed(stem.with_suffix(".npz"), times=times, frames=frames)
        written.append(stem.with_suffix(".npz"))
        if kind == "points":
            continue
        fig, ax = plt.subplots(figsize=(6, 4.5))
        last = frames[-1]
        shown = ax.imshow(last, origin="upper" if kind == "depth" else "lower", cmap="viridis")
        fig.colorbar(shown, ax=ax, label="depth along the optical axis, m" if kind == "depth"
                     else "height, m")
        ax.set_title(f"{topic} at t = {times[-1]:.3f} s ({len(frames)} frames)")
        fig.savefig(stem.with_suffix(".png"), dpi=100)
        plt.close(fig)
        written.append(stem.with_suffix(".png"))
    return written
