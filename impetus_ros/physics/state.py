"""What changes from step to step: one buffer of per-particle state (the world keeps two)."""
from __future__ import annotations

import warp as wp

from .kernel_args import scalar_type


class State:
    """One buffer of per-particle state in the world's precision: loose particles first, then the
    bodies' spheres. A step reads one buffer and writes the other, so every particle sees its
    neighbours as they were at the start of the step."""

    def __init__(self, n: int, precision: str, device: str):
        scalar = scalar_type(precision)
        vec3 = wp.types.vector(3, scalar)
        self.x = wp.zeros(n, dtype=vec3, device=device)
        self.v = wp.zeros(n, dtype=vec3, device=device)
        self.w = wp.zeros(n, dtype=vec3, device=device)
        self.q = wp.zeros(n, dtype=wp.types.quaternion(scalar), device=device)
        self.ncontact = wp.zeros(n, dtype=wp.int32, device=device)
        self.stale = wp.ones(1, dtype=wp.int32, device=device)  # neighbours/verlet.py: rebuild first
        self.clock = wp.zeros(1, dtype=wp.int32, device=device)  # steps done (the step kernel counts)


def leading(a: wp.array, n: int) -> wp.array:
    """The first ``n`` entries of a per-particle array (the loose particles: bodies' spheres
    follow them), as a view."""
    if n == a.shape[0]:
        return a
    if n == 0:  # Warp refuses an empty slice
        return wp.empty(0, dtype=a.dtype, device=a.device)
    return a[:n]
