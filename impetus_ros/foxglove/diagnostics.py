"""diagnostic_msgs/DiagnosticArray as CDR bytes (the layout rclpy's serializer writes)."""
from __future__ import annotations

from dataclasses import dataclass, field

from impetus_ros.runtime.health import OK
from impetus_ros.wire.cdr_writer import CdrWriter


@dataclass
class Status:
    name: str
    level: int = OK
    message: str = ""
    hardware_id: str = ""
    values: dict = field(default_factory=dict)  # key -> anything str() can write


def diagnostic_array(stamp: tuple[int, int], statuses: list[Status], frame_id: str = "") -> bytes:
    return diagnostic_array_writer(stamp, statuses, frame_id).getvalue()


def diagnostic_array_writer(stamp, statuses, frame_id: str = "") -> CdrWriter:
    w = CdrWriter()
    w.header(*stamp, frame_id)
    w.u32(len(statuses))
    for s in statuses:
        if not 0 <= s.level <= 255:
            raise ValueError(f"diagnostic level: must be a byte (0 .. 255), got {s.level}")
        w.u8(s.level)
        w.string(s.name)
        w.string(s.message)
        w.string(s.hardware_id)
        w.u32(len(s.values))
        for k, v in s.values.items():
            w.string(str(k))
            w.string(str(v))
    return w
