"""Stepping against wall time: the steps whose time has come, and a wall-time budget per tick.

However many steps a tick asks for (steps_per_tick up to 100000, or real time at a tiny dt), the
world is stepped in chunks sized from the measured wall time per step, and the tick returns once
its budget is spent: the front end gets control back, so services, /diagnostics and Ctrl-C keep
working. Steps that do not fit are skipped (the simulation falls behind real time) and counted,
for the front end to report. One step is the smallest unit: it is never split.
"""
from __future__ import annotations

import time
from typing import Callable


# The most wall time one tick steps for: a tick that held the thread for longer would hold
# /diagnostics (1 Hz), services and client messages as long.
MAX_TICK_WALL = 0.25  # s


class RealTimeDue:
    """Steps due in real time: wall seconds passed accumulate, whole steps of dt are taken out,
    and the fraction carries over (13.3 steps a tick average 13.3; a dt longer than the tick is
    stepped every few ticks). Steps taken but not done are dropped, not owed."""

    def __init__(self):
        self.owed = 0.0  # simulated seconds due but not yet a whole step

    def steps(self, wall_seconds: float, dt: float) -> int:
        self.owed += wall_seconds
        k = int(self.owed / dt + 1e-9)
        self.owed -= k * dt
        return k


class Pacer:
    def __init__(self):
        self.step_seconds = 0.0  # wall seconds per step in the last chunk (0: not measured yet)
        self.requested = 0  # steps asked for, since the last take_counts()
        self.done = 0  # steps done, since the last take_counts()

    def run(self, target: int, budget_s: float, step: Callable[[int], int]) -> int:
        """Up to ``target`` steps through ``step(k)`` (advances at most k steps, returns how many),
        at least one, and no more once ``budget_s`` of wall time is spent. Returns the steps done."""
        start = time.perf_counter()
        done = 0
        try:
            while done < target:
                left = budget_s - (time.perf_counter() - start)
                if done and left < self.step_seconds:
                    break  # another step would not fit
                k = target - done
                if self.step_seconds > 0.0:
                    k = min(k, max(1, int(left / self.step_seconds)))
                else:
                    k = 1  # first chunk ever: measure
                t0 = time.perf_counter()
                n = step(k)
                if n <= 0:
                    break
                self.step_seconds = (time.perf_counter() - t0) / n
                done += n
        finally:
            self.requested += target
            self.done += done
        return done

    def take_counts(self) -> tuple[int, int]:
        """(requested, done) since the last call."""
        out = (self.requested, self.done)
        self.requested = self.done = 0
        return out
