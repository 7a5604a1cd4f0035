"""Particle generators used by scene files: a jittered lattice block and a uniform random cloud."""
from __future__ import annotations

import numpy as np


def block_positions(lower, upper, radius, spacing, jitter, rng) -> np.ndarray:
    """Lattice of centres at ``spacing`` filling [lower+r, upper-r]; ``jitter`` is a fraction of r.

    The jitter breaks the lattice's symmetry (a perfect lattice stacks like a crystal) while
    keeping neighbours from overlapping as long as jitter < (spacing - 2r)/r + 1.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    axes = []
    for lo, hi in zip(lower + radius, upper - radius):
        n = int(np.floor((hi - lo) / spacing + 1e-9)) + 1 if hi >= lo else 0
        axes.append(lo + spacing * np.arange(n))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if jitter > 0 and len(grid):
        grid = grid + rng.uniform(-0.5, 0.5, grid.shape) * jitter * radius
    return grid


def random_positions(lower, upper, count, rng) -> np.ndarray:
    """``count`` centres uniform in the box; overlaps are allowed (the solvers cap the push)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    return lower + rng.random((count, 3)) * (upper - lower)
