"""builtin_interfaces/Time as the wire carries it: whole seconds and nanoseconds."""
from __future__ import annotations


def split_stamp(t: float) -> tuple[int, int]:
    """Seconds -> (sec, nanosec), rounded to the nanosecond."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def stamp_of(sec: int, nanosec: int) -> float:
    """(sec, nanosec) -> seconds."""
    return sec + 1e-9 * nanosec
