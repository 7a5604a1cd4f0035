"""A log throttle per kind of message.

rclpy's ``throttle_duration_sec`` is keyed per call site, and all pose rejections are logged from
one site: a flood of NaN poses would then hide the first wrong-frame warning. Here each kind has
its own interval, and every occurrence is counted (for /diagnostics) whether logged or not.
"""
from __future__ import annotations

import time
from collections import Counter
from typing import Callable


class KindThrottle:
    def __init__(self, log: Callable[[str], None], period_s: float = 2.0):
        self._log = log
        self._period = period_s
        self._last: dict[str, float] = {}  # kind: wall time (monotonic) it was last logged
        self.counts: Counter[str] = Counter()

    def __call__(self, kind: str, text: str) -> bool:
        """Log ``text`` unless this kind was logged less than the period ago; True if logged."""
        self.counts[kind] += 1
        now = time.monotonic()
        if now - self._last.get(kind, -float("inf")) < self._period:
            return False
        self._last[kind] = now
        self._log(text)
        return True
