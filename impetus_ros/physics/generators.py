"""Particle generators used by scene files: a jittered lattice block and a uniform random cloud."""
from __future__ import annotations

import math

import numpy as np


def block_shape(lower, upper, radius, spacing) -> tuple[int, int, int]:
    """Lattice points per axis of ``block_positions``, computed without allocating anything
    (callers check the product against their limits first)."""
    shape = []
    for lo, hi in zip(lower, upper):
        lo, hi = float(lo) + radius, float(hi) - radius
        shape.append(math.floor((hi - lo) / spacing + 1e-9) + 1 if hi >= lo else 0)
    return tuple(shape)


def block_positions(lower, upper, radius, spacing, jitter, rng) -> np.ndarray:
    """Lattice of centres at ``spacing`` filling [lower+r, upper-r]; ``jitter`` is a fraction of r.

    The jitter breaks the lattice's symmetry (a perfect lattice stacks like a crystal) while
    keeping neighbours from overlapping as long as jitter < (spacing - 2r)/r + 1.
    """
    lower = np.asarray(lower, float)
    axes = [lo + radius + spacing * np.arange(n)
            for lo, n in zip(lower, block_shape(lower, upper, radius, spacing))]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if jitter > 0 and len(grid):
        grid = grid + rng.uniform(-0.5, 0.5, grid.shape) * jitter * radius
    return grid


def random_positions(lower, upper, count, rng) -> np.ndarray:
    """``count`` centres uniform in the box; overlaps are allowed (the solvers cap the push)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    return lower + rng.random((count, 3)) * (upper - lower)
