"""A step call launched without waiting (World.step(n, wait=False)): its outcome, read on demand.

A control loop that launches period n+1 before it reads period n's wrench keeps the device busy
while the host works: the loop then acts on a wrench one period old, as a controller on a ROS
graph does anyway.
"""
from __future__ import annotations

import numpy as np

# Step calls a World lets run ahead of the host's reads; the oldest is read (waited for) first.
MAX_PENDING = 4


class StepCall:
    __slots__ = ("_world", "number", "time", "epoch")

    def __init__(self, world, number: int, time: float, epoch: int):
        self._world, self.number, self.time, self.epoch = world, number, time, epoch

    def _current(self):
        if self._world.stepper.epoch != self.epoch:
            raise RuntimeError(f"step call {self.number}: the world was reset or loaded since; "
                               f"its outcome is gone with the state it ran on")

    @property
    def done(self) -> bool:
        """Whether the call's outcome has been read (it may be read now, without waiting)."""
        self._current()
        stepper = self._world.stepper
        stepper.settle(through=self.number, ready_only=True)
        return stepper.settled >= self.number

    def wait(self):
        """Read this call's outcome (and every earlier one's), waiting for the device; raises
        SimulationFault as World.step would have; RuntimeError after a reset or load."""
        self._current()
        self._world.stepper.settle(through=self.number)
        self._world._check_finite()

    def collider_wrench(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World.collider_wrench as it was at the end of this call: averaged from the last read
        for ``name`` to this call's end. RuntimeError once a later call's outcome has been read
        (its sums replaced this call's): ask the World then."""
        self.wait()
        if self._world.stepper.settled != self.number:
            raise RuntimeError(f"step call {self.number}: a later call's outcome has been read; "
                               f"World.collider_wrench has the newest")
        return self._world.colliders.wrench(name, self.time)
