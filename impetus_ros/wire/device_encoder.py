"""Messages written on the simulation's device into double-buffered (pinned) host memory.

A message is prefix + rows + suffix (see cloud.py, pose_array.py). The prefix and suffix are a
few dozen bytes built on the host; the rows (N * row bytes) are written by a Warp kernel from the
world's device arrays:

- CUDA: the kernel runs on the world's stream right after the step that made the state (so it
  reads exactly that state, and the next step cannot overwrite it before the kernel has read
  it), into a device buffer of the slot; one asynchronous copy on a separate copy stream moves
  the rows into the slot's pinned host buffer while the next steps run. ``Slot.ready`` polls
  the copy's event; nothing waits for it.
- CPU: the kernel writes straight into the slot's host buffer; the slot is ready at once.

Each encoder has two slots: one may be on its way to the subscribers (publishing from another
thread reads it) while the next message is written into the other. When both are still busy,
``encode`` returns None and that message is skipped (the latest state is what matters).

Messages start 4 bytes before an 8-byte boundary of their host buffer, so the rows, which the CDR rules align
relative to the end of the 4-byte encapsulation header, are aligned in memory too (float64
poses need it on the device's copy and in the CPU kernel's typed view).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import warp as wp

from . import cloud, kernels, pose_array
from .cdr_writer import CdrWriter


@dataclass(frozen=True)
class Layout:
    """A message kind: its prefix, its rows (columns of one scalar type) and its suffix."""
    name: str
    prefix: Callable[[tuple[int, int], str, int], CdrWriter]
    columns: int
    dtype: type  # warp scalar of the rows
    suffix: bytes
    fill: Callable[[dict, wp.array, str], None]  # launch the kernel: (device arrays, rows, device)

    @property
    def row_bytes(self) -> int:
        return self.columns * wp.types.type_size_in_bytes(self.dtype)


def cloud_layout(with_radius: bool = False) -> Layout:
    def fill(a, rows, device):
        kernels.eval_rows(kernels.cloud_rows, [a["position"], a["velocity"], a["radius"], int(with_radius)],
                          rows, device)
    return Layout("cloud", lambda stamp, frame, n: cloud.prefix(stamp, frame, n, with_radius),
                  cloud.point_step(with_radius) // 4, wp.float32, cloud.SUFFIX, fill)


def pose_layout() -> Layout:
    def fill(a, rows, device):
        kernels.eval_rows(kernels.pose_rows, [a["position"], a["orientation"]], rows, device)
    return Layout("poses", pose_array.prefix, pose_array.COLUMNS, wp.float64, pose_array.SUFFIX, fill)


class Slot:
    """One message buffer: host memory (pinned on CUDA) and, on CUDA, the device rows."""

    def __init__(self, device: wp.context.Device):
        self.device = device
        self.host = None  # wp.array uint8 on the CPU
        self.rows_dev = None  # wp.array uint8 on the CUDA device
        self.view: np.ndarray | None = None  # the message bytes inside host
        self.offset = 0  # where view starts in host
        self.event = None
        self.busy = False

    def reserve(self, total: int, rows_bytes: int):
        if self.host is None or self.host.shape[0] < total + 8:
            cap = int((total + 8) * 1.25)  # a few particles more need no new allocation
            self.host = wp.empty(cap, dtype=wp.uint8, device="cpu", pinned=self.device.is_cuda)
        if self.device.is_cuda and (self.rows_dev is None or self.rows_dev.shape[0] < rows_bytes):
            self.rows_dev = wp.empty(max(int(rows_bytes * 1.25), 8), dtype=wp.uint8, device=self.device)
        self.offset = (4 - self.host.ptr) % 8  # the message starts 4 bytes before an 8-byte boundary
        self.view = self.host.numpy()[self.offset:self.offset + total]

    @property
    def ready(self) -> bool:
        """The message bytes are complete in host memory."""
        return self.event is None or self.event.is_complete

    def release(self):
        """The bytes have been handed off: the slot may be written again."""
        self.busy = False
        self.event = None


class DeviceEncoder:
    """Writes one message kind from the world's device arrays into one of two slots."""

    def __init__(self, layout: Layout, device):
        self.layout = layout
        self.device = wp.get_device(device)
        self.slots = [Slot(self.device), Slot(self.device)]
        self.copy_stream = wp.Stream(self.device) if self.device.is_cuda else None
        self.skipped = 0  # messages not written: both slots busy

    def encode(self, stamp: tuple[int, int], frame_id: str, arrays: dict, n: int) -> Slot | None:
        """Start writing the message of the state in ``arrays`` (World.device_arrays()); returns
        its slot (poll ``ready``; ``release`` it once published), or None when both are busy."""
        slot = next((s for s in self.slots if not s.busy), None)
        if slot is None:
            self.skipped += 1
            return None
        lay = self.layout
        head = lay.prefix(stamp, frame_id, n).getvalue()
        rows_bytes = n * lay.row_bytes
        total = len(head) + rows_bytes + len(lay.suffix)
        slot.reserve(total, rows_bytes)
        slot.busy = True
        view = slot.view
        view[:len(head)] = np.frombuffer(head, np.uint8)
        view[len(head) + rows_bytes:] = np.frombuffer(lay.suffix, np.uint8)
        if n == 0:
            return slot
        if self.device.is_cuda:
            rows = wp.array(ptr=slot.rows_dev.ptr, dtype=lay.dtype, shape=(n, lay.columns),
                            device=self.device)
            lay.fill(arrays, rows, self.device)
            # the copy waits for the kernel, not for anything launched on the world's stream later
            self.copy_stream.wait_event(wp.get_stream(self.device).record_event())
            host_offset = slot.offset + len(head)
            wp.copy(slot.host, slot.rows_dev, dest_offset=host_offset, src_offset=0,
                    count=rows_bytes, stream=self.copy_stream)
            slot.event = self.copy_stream.record_event()
        else:
            rows = wp.array(ptr=slot.host.ptr + slot.offset + len(head), dtype=lay.dtype,
                            shape=(n, lay.columns), device="cpu")
            lay.fill(arrays, rows, "cpu")
        return slot


def marker_points(arrays: dict, n: int, stride: int, vmax: float, device) -> tuple[np.ndarray, np.ndarray]:
    """Every stride-th particle's position (M,3 float64) and speed colour (M,4 float32), gathered
    on the device so only M points cross to the host."""
    m = (n + stride - 1) // stride if n else 0
    points = wp.empty((m, 3), dtype=wp.float64, device=device)
    colors = wp.empty((m, 4), dtype=wp.float32, device=device)
    if m:
        wp.launch(kernels.marker_rows, dim=m, device=device,
                  inputs=[arrays["position"], arrays["velocity"], int(stride), float(vmax), points, colors])
    return points.numpy(), colors.numpy()
