"""Simulation time of a recorded message: the stamp the node put in it (its header's, /clock's
time, a MarkerArray's first marker's), read from the first bytes of the CDR without decoding the
rest. The bag's own timestamps are receive times (wall clock) and say nothing about it."""
from __future__ import annotations

import struct
from typing import Callable

from impetus_ros.wire.marker_decode import marker_array_stamp
from impetus_ros.wire.stamp import stamp_of

from .reader import TYPESTORE

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
STAMP_FIRST = ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")  # a first field read as time


def leading_stamp(raw: bytes) -> float | None:
    """The time in the first field (a Header starts with its stamp); None when cut short."""
    if len(raw) < 12:
        return None
    order = "<" if raw[1] == 1 else ">"  # CDR encapsulation 0x0001: little-endian
    sec, nanosec = struct.unpack_from(order + "iI", raw, 4)
    return stamp_of(sec, nanosec)


def stamp_reader(msgtype: str) -> Callable[[bytes], float | None] | None:
    """How to read a message type's simulation time; None for a type that carries none."""
    if msgtype == MARKER_ARRAY:
        return marker_array_stamp
    fields = TYPESTORE.fielddefs.get(msgtype, ((), ()))[1]
    if fields and fields[0][1][1] in STAMP_FIRST:
        return leading_stamp
    return None
