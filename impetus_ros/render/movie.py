"""Write frames to a movie: MP4 (H.264) through imageio-ffmpeg's ffmpeg, or a GIF through Pillow,
which is also what an .mp4 becomes when no ffmpeg can be found."""
from __future__ import annotations

import os
import shutil
import warnings
from pathlib import Path

import imageio.v2 as iio2
import imageio.v3 as iio3
import numpy as np

VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi")


def ffmpeg_exe() -> str | None:
    """The ffmpeg imageio-ffmpeg would run, or None when there is none that can be run."""
    import imageio_ffmpeg
    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()  # IMAGEIO_FFMPEG_EXE is taken untested
    except RuntimeError:
        return None
    found = shutil.which(exe)
    return found if found and os.access(found, os.X_OK) else None


def check_size(path: Path, width: int, height: int) -> None:
    """H.264 in yuv420p needs even sizes; say so before any frame is rendered."""
    if Path(path).suffix.lower() in VIDEO_SUFFIXES and (width % 2 or height % 2):
        raise ValueError(f"--size {width}x{height}: a video needs an even width and height")


class MovieWriter:
    """`with MovieWriter(path, fps) as m: m.append(frame)`; `m.path` is the file written (a .gif
    beside `path` when `path` asks for a video and no ffmpeg is found: `m.fell_back` says so)."""

    def __init__(self, path: Path | str, fps: float, quality: float = 7.0):
        self.path = Path(path)
        self.fps = float(fps)
        self.fell_back = False
        suffix = self.path.suffix.lower()
        if suffix not in VIDEO_SUFFIXES + (".gif",):
            raise ValueError(f"{self.path}: unknown movie type {suffix or '(none)'}: "
                             f"use .mp4 (or {', '.join(VIDEO_SUFFIXES[1:])}) or .gif")
        if suffix in VIDEO_SUFFIXES and ffmpeg_exe() is None:
            self.path = self.path.with_suffix(".gif")
            self.fell_back = True
            warnings.warn(f"no ffmpeg found (imageio-ffmpeg): writing {self.path} instead",
                          stacklevel=2)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.suffix.lower() == ".gif":
            self._writer = iio3.imopen(self.path, "w", plugin="pillow")
            self._gif = True
        else:
            self._writer = iio2.get_writer(self.path, format="FFMPEG", mode="I", fps=self.fps,
                                           codec="libx264", quality=quality, macro_block_size=2,
                                           ffmpeg_log_level="error")
            self._gif = False
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        if self._gif:
            # Pillow keeps GIF frames until close; durations are whole centiseconds in the file
            self._writer.write(frame, is_batch=False, duration=1000.0 / self.fps, loop=0)
        else:
            self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        self._writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
