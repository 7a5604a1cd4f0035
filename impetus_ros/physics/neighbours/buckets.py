"""The grid the neighbour list is built from: cell buckets as linked lists, in two launches.

A cell of side ``cell_size`` maps onto a bucket of a table of dims_x x dims_y x dims_z buckets by
wrapping each of its three indices (as Warp's HashGrid does), so the 27 cells around any cell are
27 distinct buckets (every dims >= 4). Each particle pushes itself onto its bucket with an atomic
exchange: head[bucket] becomes i and next[i] the previous head. No sort and no scan, so no
temporary allocation: the build can sit in a conditional graph node and run only when the list is
rebuilt (verlet.py), which Warp's HashGrid cannot (its sort allocates inside the graph). The order
inside a bucket is the atomics' order; the neighbour list sorts what it gathers.

The table has about two buckets a particle, split among the axes by ``fit`` to the cells the
particles occupy along each (counted, not spanned, so one far particle does not stretch it): a
flat bed gets a flat table, and distant cells seldom share a bucket (a query would walk their
particles too). The split lives on the device (``dims``: each axis' mask), so ``fit`` changes it
without a recorded graph noticing; the list is rebuilt after it (the cell order's reorder).

A build empties only the buckets the previous build filled (each particle remembers its bucket),
not the whole table: N writes instead of the table's size.
"""

import functools
import math

import numpy as np
import warp as wp

from ..kernel_args import scalar_type

EMPTY = wp.constant(-1)
# Cell indices are clamped here before the cast to int: a wild coordinate lands in a far cell
# instead of overflowing (its bucket is then shared with others: slower, never wrong).
CELL_LIMIT = 1 << 30


def hash_dim_for(count: int) -> int:
    """Cells per axis of Warp's HashGrid (the renderer's, the sensors') for ``count`` points: at
    least 8 cells per point, so distant cells seldom alias onto each other (a query then walks
    their points too), and at most 256^3: that table is cleared whole at every build, so its size
    costs time."""
    want = 2.0 * max(count, 1) ** (1.0 / 3.0)
    return int(min(256, max(16, 2 ** math.ceil(math.log2(want)))))


# Buckets of a list's table per particle (about: a power of two), and its bounds
BUCKETS_PER_PARTICLE = 2
MIN_BITS, MAX_BITS = 6, 30
AXIS_MIN_BITS = wp.constant(2)  # dims >= 4: the 27 cells around a cell are distinct buckets
# fit() counts the occupied cell coordinates of each axis modulo this many (a longer axis is
# counted as this long: its table then wraps it)
COORD_BINS = 1 << 14
COORD_MASK = wp.constant(COORD_BINS - 1)


def table_bits_for(count: int) -> int:
    """log2 of the bucket table's size for ``count`` particles."""
    want = BUCKETS_PER_PARTICLE * max(count, 1)
    return int(min(MAX_BITS, max(MIN_BITS, math.ceil(math.log2(want)))))


def cube_masks(bits: int) -> tuple:
    """The table's split before any fit: as even as a power of two allows (x, y get the rest)."""
    b = [bits // 3] * 3
    for a in range(bits % 3):
        b[a] += 1
    return tuple((1 << k) - 1 for k in b)


@functools.lru_cache(maxsize=None)
def make_bucket_funcs(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    limit = scalar(CELL_LIMIT)

    @wp.func
    def cell_of(x: vec3, inv_cell: scalar):
        c = x * inv_cell
        return wp.vec3i(int(wp.clamp(wp.floor(c[0]), -limit, limit)),
                        int(wp.clamp(wp.floor(c[1]), -limit, limit)),
                        int(wp.clamp(wp.floor(c[2]), -limit, limit)))

    @wp.func
    def bucket_of(c: wp.vec3i, mask: wp.vec3i):
        """Each axis' dims is a power of two: & wraps negative indices too."""
        return ((c[2] & mask[2]) * (mask[1] + 1) + (c[1] & mask[1])) * (mask[0] + 1) + (c[0] & mask[0])

    @wp.func
    def bucket_around(c: wp.vec3i, k: int, mask: wp.vec3i):
        """The bucket of the k-th (0..26) of the 27 cells around and including cell c."""
        return bucket_of(c + wp.vec3i(k % 3 - 1, (k // 3) % 3 - 1, k // 9 - 1), mask)

    return cell_of, bucket_of, bucket_around


@functools.lru_cache(maxsize=None)
def make_bucket_kernels(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    cell_of, bucket_of, _ = make_bucket_funcs(precision)

    @wp.kernel(module="unique")
    def clear_buckets(stale: wp.array(dtype=wp.int32), bucket_at: wp.array(dtype=wp.int32),
                      head: wp.array(dtype=wp.int32)):
        # Only filled buckets hold anything: emptying those leaves the whole table empty. Slots
        # permuted since (cell order) still name the same set of buckets.
        if stale[0] != 0:
            head[bucket_at[wp.tid()]] = EMPTY

    @wp.kernel(module="unique")
    def push_particles(stale: wp.array(dtype=wp.int32), x: wp.array(dtype=vec3), inv_cell: scalar,
                       dims: wp.array(dtype=wp.vec3i), head: wp.array(dtype=wp.int32),
                       next_of: wp.array(dtype=wp.int32), bucket_at: wp.array(dtype=wp.int32)):
        if stale[0] != 0:
            i = wp.tid()
            b = bucket_of(cell_of(x[i], inv_cell), dims[0])
            bucket_at[i] = b
            next_of[i] = wp.atomic_exch(head, b, i)

    @wp.kernel(module="unique")
    def mark_coordinates(x: wp.array(dtype=vec3), inv_cell: scalar, seen: wp.array2d(dtype=wp.int32)):
        c = cell_of(x[wp.tid()], inv_cell)
        for a in range(3):  # every writer writes the same: no race matters
            seen[a, c[a] & COORD_MASK] = 1

    @wp.kernel(module="unique")
    def count_coordinates(seen: wp.array2d(dtype=wp.int32), occupied: wp.array(dtype=wp.int32)):
        a, k = wp.tid()
        if seen[a, k] != 0:
            wp.atomic_add(occupied, a, 1)

    @wp.kernel(module="unique")
    def split_table(occupied: wp.array(dtype=wp.int32), bits: int, dims: wp.array(dtype=wp.vec3i)):
        # Each axis gets the bits its occupied coordinates (and the cell either side) need; too
        # many in all: the widest axes give bits up (they wrap); bits over: to the widest axes
        # (room for the bed to spread).
        need = wp.vec3i(AXIS_MIN_BITS, AXIS_MIN_BITS, AXIS_MIN_BITS)
        for a in range(3):
            while (1 << need[a]) < occupied[a] + 2:
                need[a] = need[a] + 1
        total = int(need[0] + need[1] + need[2])
        while total > bits:
            w = int(0)
            for a in range(1, 3):
                if need[a] > need[w]:
                    w = a
            need[w] = need[w] - 1
            total -= 1
        turn = int(0)
        while total < bits:
            w = int(0)
            for a in range(1, 3):
                if occupied[a] > occupied[w]:
                    w = a
            a = (w + turn) % 3
            need[a] = need[a] + 1
            total += 1
            turn += 1
        dims[0] = wp.vec3i((1 << need[0]) - 1, (1 << need[1]) - 1, (1 << need[2]) - 1)

    return clear_buckets, push_particles, mark_coordinates, count_coordinates, split_table


class BucketGrid:
    def __init__(self, count: int, cell_size: float, bits: int, precision: str, device):
        if not 3 * AXIS_MIN_BITS <= bits <= MAX_BITS:
            raise ValueError(f"bucket table bits must be {3 * AXIS_MIN_BITS}..{MAX_BITS}, got {bits}")
        self.cell_size = float(cell_size)
        self.bits = int(bits)
        self.inv_cell = scalar_type(precision)(1.0 / self.cell_size)
        self.precision = precision
        self.device = device
        self.head = wp.full(1 << self.bits, -1, dtype=wp.int32, device=device)
        self.dims = wp.array([cube_masks(self.bits)], dtype=wp.vec3i, device=device)  # each axis' mask
        self.next_of = wp.full(max(count, 1), -1, dtype=wp.int32, device=device)
        self.bucket_at = wp.zeros(max(count, 1), dtype=wp.int32, device=device)  # bucket 0: already empty
        self._seen = None  # fit's scratch, made at its first call

    def fit(self, x: wp.array, count: int):
        """Split the table among the axes by the cells the first ``count`` of ``x`` occupy along
        each (module docstring); the next build must then be a rebuild (its buckets moved)."""
        if count <= 0:
            return
        _, _, mark, tally, split = make_bucket_kernels(self.precision)
        if self._seen is None:
            self._seen = wp.zeros((3, COORD_BINS), dtype=wp.int32, device=self.device)
            self._occupied = wp.zeros(3, dtype=wp.int32, device=self.device)
        self._seen.zero_()
        self._occupied.zero_()
        wp.launch(mark, dim=count, inputs=[x, self.inv_cell, self._seen], device=self.device)
        wp.launch(tally, dim=(3, COORD_BINS), inputs=[self._seen, self._occupied], device=self.device)
        wp.launch(split, dim=1, inputs=[self._occupied, self.bits, self.dims], device=self.device)

    def accepts(self, masks) -> bool:
        """Whether ``masks`` (a saved ``dims``: one row of three) split this table: each axis'
        mask 2^k - 1 with k >= AXIS_MIN_BITS, the k adding up to the table's bits (anything else
        would share buckets between a cell's neighbours or index past the table)."""
        m = np.asarray(masks)
        if m.shape != (1, 3) or m.dtype.kind not in "iu":
            return False
        size = m[0].astype(np.int64) + 1
        if (size < (1 << AXIS_MIN_BITS)).any() or (size & (size - 1)).any():
            return False
        return int(np.log2(size).round().sum()) == self.bits

    def shape(self) -> tuple:
        """(dims_x, dims_y, dims_z) as fitted (a copy from the device)."""
        return tuple(int(m) + 1 for m in self.dims.numpy()[0])

    def launches(self, x: wp.array, stale: wp.array) -> list:
        """The build, as recorded launches (run when ``stale[0]`` is set; else they do nothing)."""
        clear, push = make_bucket_kernels(self.precision)[:2]
        if x.shape[0] > self.bucket_at.shape[0]:
            raise ValueError(f"bucket grid holds {self.bucket_at.shape[0]} particles, not {x.shape[0]}")
        return [wp.launch(clear, dim=self.bucket_at.shape[0], inputs=[stale, self.bucket_at, self.head],
                          device=self.device, record_cmd=True),
                wp.launch(push, dim=x.shape[0], inputs=[stale, x, self.inv_cell, self.dims,
                                                        self.head, self.next_of, self.bucket_at],
                          device=self.device, record_cmd=True)]
