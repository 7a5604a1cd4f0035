"""The grid the neighbour list is built from: cell buckets as linked lists, in two launches.

A cell of side ``cell_size`` maps onto a bucket of a dims^3 table by wrapping each of its three
indices (as Warp's HashGrid does), so the 27 cells around any cell are 27 distinct buckets
(dims >= 3). Each particle pushes itself onto its bucket with an atomic exchange: head[bucket]
becomes i and next[i] the previous head. No sort and no scan, so no temporary allocation: the
build can sit in a conditional graph node and run only when the list is rebuilt
(verlet.py), which Warp's HashGrid cannot (its sort allocates inside the graph). The order
inside a bucket is the atomics' order; the neighbour list sorts what it gathers.

A build empties only the buckets the previous build filled (each particle remembers its bucket),
not the whole table: N writes instead of dims^3 (16.7M entries, 67 MB, at 1M particles), so the
table's size costs memory but no time.
"""

import functools
import math

import warp as wp

from ..kernel_args import scalar_type

EMPTY = wp.constant(-1)
# Cell indices are clamped here before the cast to int: a wild coordinate lands in a far cell
# instead of overflowing (its bucket is then shared with others: slower, never wrong).
CELL_LIMIT = 1 << 30


def hash_dim_for(count: int) -> int:
    """Cells per axis of a hashed cell table for ``count`` points: at least 8 cells per point, so
    distant cells seldom alias onto each other (a query then walks their points too), and at
    most 256^3. A table cleared whole at every build (Warp's HashGrid, as the renderer uses it)
    costs time in its size; the bucket grid clears only the buckets it filled, so for it the cap
    bounds memory only."""
    want = 2.0 * max(count, 1) ** (1.0 / 3.0)
    return int(min(256, max(16, 2 ** math.ceil(math.log2(want)))))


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
    def bucket_of(c: wp.vec3i, mask: int):
        dims = mask + 1  # a power of two: & wraps negative indices too
        return ((c[2] & mask) * dims + (c[1] & mask)) * dims + (c[0] & mask)

    @wp.func
    def bucket_around(c: wp.vec3i, k: int, mask: int):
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
                       mask: int, head: wp.array(dtype=wp.int32), next_of: wp.array(dtype=wp.int32),
                       bucket_at: wp.array(dtype=wp.int32)):
        if stale[0] != 0:
            i = wp.tid()
            b = bucket_of(cell_of(x[i], inv_cell), mask)
            bucket_at[i] = b
            next_of[i] = wp.atomic_exch(head, b, i)

    return clear_buckets, push_particles


class BucketGrid:
    def __init__(self, count: int, cell_size: float, dims: int, precision: str, device):
        if dims < 3 or dims & (dims - 1):
            raise ValueError(f"bucket grid dims must be a power of two >= 3, got {dims}")
        self.cell_size = float(cell_size)
        self.mask = int(dims - 1)
        self.inv_cell = scalar_type(precision)(1.0 / self.cell_size)
        self.precision = precision
        self.device = device
        self.head = wp.full(dims ** 3, -1, dtype=wp.int32, device=device)
        self.next_of = wp.full(max(count, 1), -1, dtype=wp.int32, device=device)
        self.bucket_at = wp.zeros(max(count, 1), dtype=wp.int32, device=device)  # bucket 0: already empty

    def launches(self, x: wp.array, stale: wp.array) -> list:
        """The build, as recorded launches (run when ``stale[0]`` is set; else they do nothing)."""
        clear, push = make_bucket_kernels(self.precision)
        if x.shape[0] > self.bucket_at.shape[0]:
            raise ValueError(f"bucket grid holds {self.bucket_at.shape[0]} particles, not {x.shape[0]}")
        return [wp.launch(clear, dim=self.bucket_at.shape[0], inputs=[stale, self.bucket_at, self.head],
                          device=self.device, record_cmd=True),
                wp.launch(push, dim=x.shape[0], inputs=[stale, x, self.inv_cell, self.mask,
                                                        self.head, self.next_of, self.bucket_at],
                          device=self.device, record_cmd=True)]
