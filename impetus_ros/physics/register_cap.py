"""The step kernel's register cap on CUDA, chosen for the launch it serves.

The fused step kernel wants more registers than it can have without losing blocks per SM. A
lower cap fits more blocks on an SM (more threads in flight to hide memory latency) but spills
more. The kernel is latency bound, so its time goes roughly with the number of waves a launch
needs (a wave: every SM holding as many blocks as its registers allow), and within the same
number of waves, a higher cap (fewer spills) is cheaper. So: the highest cap among those that
need the fewest waves. A launch that fits one wave at a high cap keeps it; a launch of many waves
takes the lowest cap here, below which the spills cost more than the occupancy buys.
"""
from __future__ import annotations

import math

# Caps tried, highest first; below the last the spills dominate.
CAPS = (96, 80, 72, 64)
REGISTERS_PER_SM = 65536  # every CUDA architecture since Maxwell
AUTO = "auto"


def blocks_per_sm(cap: int, block_dim: int) -> int:
    return max(1, REGISTERS_PER_SM // (cap * block_dim))


def waves(threads: int, cap: int, block_dim: int, sm_count: int) -> int:
    blocks = math.ceil(threads / block_dim)
    return math.ceil(blocks / (blocks_per_sm(cap, block_dim) * sm_count))


def register_cap(threads: int, block_dim: int, sm_count: int) -> int:
    """The cap for a launch of ``threads`` in blocks of ``block_dim`` on ``sm_count`` SMs (see
    the module docstring)."""
    if threads < 1 or block_dim < 1 or sm_count < 1:
        raise ValueError(f"register_cap: threads, block_dim and sm_count must be >= 1, "
                         f"got {threads}, {block_dim}, {sm_count}")
    fewest = min(waves(threads, cap, block_dim, sm_count) for cap in CAPS)
    return next(cap for cap in CAPS if waves(threads, cap, block_dim, sm_count) == fewest)


def resolve(setting, threads: int, block_dim: int, device) -> int | None:
    """LaunchSettings.max_registers for a launch of ``threads`` on the Warp ``device``: AUTO picks
    by ``register_cap`` on CUDA; an int is kept; None is no cap."""
    if setting != AUTO:
        return setting
    if not device.is_cuda:  # ignored there; the highest keeps the CPU build as it was
        return CAPS[0]
    return register_cap(max(threads, 1), block_dim, device.sm_count)
