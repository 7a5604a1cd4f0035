"""How many spheres particles/markers draws, and the one stride that keeps them within a bound.

The message has one SPHERE_LIST for the loose particles and one for each rigid body drawn as its
spheres (a cluster or a mesh; a box or a cylinder is a single CUBE or CYLINDER). RViz's cost is
the spheres of all of them together, so the bound counts them together: every k-th sphere of each
list, its first kept, so that no body ever vanishes from the view.
"""
from __future__ import annotations

from collections.abc import Sequence

from impetus_ros.wire.body_markers import draws_spheres


def sphere_lists(world) -> list[int]:
    """Spheres in each SPHERE_LIST: the loose particles, then each body drawn as its spheres."""
    return [world.count, *(len(s.sphere_radii) for s in world.body_shapes if draws_spheres(s))]


def drawn_count(sizes: Sequence[int], stride: int) -> int:
    """Spheres drawn at ``stride``: every stride-th of each list, its first included."""
    return int(sum(-(-int(n) // stride) for n in sizes))


def marker_stride(sizes: Sequence[int], max_markers: int) -> int:
    """The smallest stride that draws at most ``max_markers`` spheres of the lists ``sizes``
    together. Where one sphere a list is already more, the stride that draws one each: every body
    stays in view (the bound's only exception)."""
    sizes = [int(n) for n in sizes if n > 0]
    if not sizes:
        return 1
    lo, hi = 1, max(sizes)  # at hi every list draws one sphere
    if drawn_count(sizes, hi) > max_markers:
        return hi
    while lo < hi:  # drawn_count falls as the stride grows
        mid = (lo + hi) // 2
        if drawn_count(sizes, mid) <= max_markers:
            hi = mid
        else:
            lo = mid + 1
    return lo

