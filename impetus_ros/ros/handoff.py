"""Publishing serialized messages from a thread of their own, straight from our buffers.

``Publisher.publish(bytes)`` needs a ``bytes`` object (one copy of the message) and holds the GIL
while pybind11 copies it again and Fast DDS takes it: ~45 ms for a 56 MB PoseArray on this
machine, during which no other Python code runs, so a publishing thread would stall the stepping
thread anyway. rcl's ``rcl_publish_serialized_message`` called through ctypes takes the message
where it lies (our pinned buffer: no copy before Fast DDS's own) and ctypes releases the GIL for
the call, so the node keeps stepping while it runs.

Why this is safe:
- rcl documents ``rcl_publish_serialized_message`` as thread-safe (for one publisher and message
  pair at a time); only this thread publishes on the publishers handed to it, and the executor
  thread never does.
- The rcl publisher stays alive for the call: the job holds the rclpy Publisher (no garbage
  collection), and ``HandOff.close()`` (called by the node before it destroys its publishers)
  finishes and joins the thread first. A context shut down meanwhile (Ctrl-C) only makes the call
  return an error, which is dropped.
- The buffer is not written while it is published: the encoder's slot stays busy until the job
  releases it (double buffering).

Where librcl cannot be bound (another rclpy), the thread falls back to ``publish(bytes)``: slower,
but the same messages.
"""
from __future__ import annotations

import ctypes
import queue
import threading
import time

import numpy as np


class _ErrorString(ctypes.Structure):
    _fields_ = [("str", ctypes.c_char * 1024)]


class _SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t (rcl_serialized_message_t)
    _fields_ = [("buffer", ctypes.c_void_p), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", ctypes.c_void_p * 5)]


class RclPublish:
    """ctypes binding of rcl_publish_serialized_message (GIL released during the call)."""

    def __init__(self):
        rcl = ctypes.CDLL("librcl.so")  # already loaded by rclpy: the same library
        rcutils = ctypes.CDLL("librcutils.so")
        self._publish = rcl.rcl_publish_serialized_message
        self._publish.argtypes = [ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.c_void_p]
        self._publish.restype = ctypes.c_int32
        self._error = rcutils.rcutils_get_error_string
        self._error.restype = _ErrorString
        self._reset = rcutils.rcutils_reset_error

    def __call__(self, rcl_publisher: int, data: np.ndarray):
        msg = _SerializedMessage(buffer=data.ctypes.data, buffer_length=data.nbytes,
                                 buffer_capacity=data.nbytes)
        ret = self._publish(rcl_publisher, ctypes.byref(msg), None)
        if ret != 0:
            why = self._error().str.decode(errors="replace")
            self._reset()
            raise RuntimeError(f"rcl_publish_serialized_message returned {ret}: {why}")


def bind_rcl() -> RclPublish | None:
    try:
        return RclPublish()
    except (OSError, AttributeError):
        return None


class HandOff:
    """One thread that publishes prepared message buffers in the order they are submitted."""

    def __init__(self, on_error, use_rcl: bool = True):
        self.rcl = bind_rcl() if use_rcl else None
        self._on_error = on_error  # called (from this thread) with a one-line text
        self._jobs: queue.Queue = queue.Queue()
        self.seconds = {}  # topic: wall seconds of its last hand-off
        self._thread = threading.Thread(target=self._run, name="impetus_handoff", daemon=True)
        self._thread.start()

    @property
    def zero_copy(self) -> bool:
        return self.rcl is not None

    def submit(self, topic: str, publisher, data: np.ndarray, done):
        """Publish ``data`` (uint8, one serialized message) on ``publisher``; then ``done()``."""
        pointer = publisher.handle.pointer if self.rcl is not None else None  # read here, once
        self._jobs.put((topic, publisher, pointer, data, done))

    @property
    def pending(self) -> int:
        return self._jobs.unfinished_tasks

    def wait(self, timeout: float = 5.0) -> bool:
        """Until every submitted message is handed off (tests, benchmarks)."""
        end = time.monotonic() + timeout
        while self._jobs.unfinished_tasks and time.monotonic() < end:
            time.sleep(0.001)
        return not self._jobs.unfinished_tasks

    def _run(self):
        while True:
            job = self._jobs.get()
            if job is None:
                self._jobs.task_done()
                return
            topic, publisher, pointer, data, done = job
            t0 = time.perf_counter()
            try:
                if self.rcl is not None:
                    self.rcl(pointer, data)
                else:
                    publisher.publish(data.tobytes())
            except Exception as exc:  # a context shut down under it, or a Fast DDS refusal
                self._on_error(f"{topic}: {type(exc).__name__}: {exc}")
            finally:
                self.seconds[topic] = time.perf_counter() - t0
                done()
                self._jobs.task_done()

    def close(self, timeout: float = 5.0):
        """Publish what is queued, then stop the thread (before the publishers are destroyed)."""
        if self._thread.is_alive():
            self._jobs.put(None)
            self._thread.join(timeout)
