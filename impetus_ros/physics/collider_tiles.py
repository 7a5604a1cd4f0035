"""Which particles the step's collider code must see, a tile at a time, so the rest of a bed
runs a step kernel without it.

A tile is 2^TILE_SHIFT consecutive slots: with the state in cell order, a compact stretch of the
bed, and whole warps. At every neighbour-list rebuild each tile gets the box its particles may be
in until the next one (where the list saw them, padded by half the skin, past which a particle
calls a rebuild, and by the largest radius). Every substep ``mark_near_tiles`` marks the tiles
whose box reaches into some collider's box and bounding sphere, the test each particle's own
(collider_calls.near_collider) would pass first; the step then runs as two launches of the
step kernel: the tiles near no collider with no collider code in it (registers a stirring ball
or a tool costs every thread of one fused kernel otherwise), and the marked tiles with it. Each
particle is stepped by exactly one of them, with the same arithmetic: on the CPU the two give
the single kernel's step bit for bit.
"""

import functools

import warp as wp

from .kernel_args import arg_structs, scalar_type

TILE_SHIFT = wp.constant(7)  # 128 slots a tile: the step kernel's block
# The box pads half the skin and the largest radius by this much more, for the round-off of the
# step's half-skin test and of the box (float32 coordinates of a few metres: ~1e-7 m).
PAD_SLACK = 1.0e-3


@functools.lru_cache(maxsize=None)
def make_tile_kernels(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    ColliderArgs = arg_structs(precision).colliders

    @wp.kernel(module="unique")
    def bound_tiles(stale: wp.array(dtype=wp.int32), x_built: wp.array(dtype=vec3), count: int,
                    pad: scalar, lo: wp.array(dtype=vec3), hi: wp.array(dtype=vec3)):
        if stale[0] == 0:  # (the list was not rebuilt: the boxes hold)
            return
        t = wp.tid()
        first = t << TILE_SHIFT
        last = wp.min(first + (1 << TILE_SHIFT), count)
        a = x_built[first]
        b = a
        for i in range(first + 1, last):
            p = x_built[i]
            a = wp.min(a, p)
            b = wp.max(b, p)
        pads = vec3(pad, pad, pad)
        lo[t] = a - pads
        hi[t] = b + pads

    @wp.kernel(module="unique")
    def mark_near_tiles(lo: wp.array(dtype=vec3), hi: wp.array(dtype=vec3), col: ColliderArgs,
                        near_tile: wp.array(dtype=wp.int32)):
        t = wp.tid()
        a = lo[t]
        b = hi[t]
        near = int(0)
        for c in range(col.count):
            centre = col.x[c]
            ext = col.extent[c]
            # the box's point nearest the collider's origin, and the axes' overlap test
            nearest = wp.min(wp.max(centre, a), b)
            reach = wp.abs(nearest - centre)
            if reach[0] <= ext[0] and reach[1] <= ext[1] and reach[2] <= ext[2]:
                if wp.length(nearest - centre) <= col.bound[c]:
                    near = int(1)
                    break
        near_tile[t] = near

    return bound_tiles, mark_near_tiles


AUTO = "auto"
# AUTO: split from this many slots on (below it the two launches cost more than the code saves)
TILED_FROM = 32768


def wanted(setting, count: int) -> bool:
    """LaunchSettings.collider_tiles: True, False, or AUTO (from TILED_FROM slots on)."""
    if setting == AUTO:
        return count >= TILED_FROM
    return bool(setting)


def checked(setting):
    """A LaunchSettings.collider_tiles value as given (ValueError otherwise)."""
    if isinstance(setting, bool) or (isinstance(setting, str) and setting == AUTO):
        return setting
    raise ValueError(f"collider_tiles: True, False or {AUTO!r}, got {setting!r}")


def tile_count(count: int) -> int:
    return (count + (1 << TILE_SHIFT) - 1) >> TILE_SHIFT


class ColliderTiles:
    """The tiles of ``count`` slots: their boxes (bounded where the list is rebuilt) and which
    are near a collider this substep (``near_tile``, which the step kernel reads)."""

    name = "collider_tiles"

    def __init__(self, count: int, half_skin: float, r_max: float, precision: str, device: str):
        self.count = count
        self.precision = precision
        self.device = device
        scalar = scalar_type(precision)
        vec3 = wp.types.vector(3, scalar)
        n = tile_count(count)
        self.lo = wp.zeros(n, dtype=vec3, device=device)
        self.hi = wp.zeros(n, dtype=vec3, device=device)
        self.near_tile = wp.ones(n, dtype=wp.int32, device=device)
        self._pad = scalar((half_skin + r_max) * (1.0 + PAD_SLACK))
        self._mark = None

    def bound_launch(self, x_built: wp.array):
        """The recorded launch that boxes the tiles where ``x_built`` says the list saw them
        (``launch(stale)``: it runs where the flag is up, as the rebuild does)."""
        bound = make_tile_kernels(self.precision)[0]

        def launch(stale: wp.array):
            return wp.launch(bound, dim=len(self.lo), inputs=[stale, x_built, self.count, self._pad,
                                                              self.lo, self.hi],
                             device=self.device, record_cmd=True)
        return launch

    def mark(self, collider_args):
        """Mark the tiles near a collider at the colliders' pose of this substep."""
        if self._mark is None:  # the colliders' arrays are the world's for good: packed once
            self._mark = wp.launch(make_tile_kernels(self.precision)[1], dim=len(self.lo),
                                   inputs=[self.lo, self.hi, collider_args, self.near_tile],
                                   device=self.device, record_cmd=True)
        self._mark.launch()
