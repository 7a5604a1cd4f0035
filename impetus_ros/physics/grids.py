"""Neighbour grids. Both are rebuilt from the positions at the start of every step.

- SortedGrid: Warp's HashGrid (points sorted by hashed cell, cell start/end ranges). The hash has
  no domain bounds and a cell lists every point in it, so no contact is ever lost.
- SlotsGrid: the seed's fixed grid (64^3 cells x 4 slots filled with atomics). Particles that find
  their cell full, or fall outside the domain, are invisible to their neighbours; it counts them.
"""

import functools
import math

import numpy as np
import warp as wp

from .kernel_args import scalar_type


def hash_dim_for(count: int) -> int:
    """Cells per axis of the hash table: at least 8 cells per particle, so distant cells seldom
    alias onto each other (a query then walks their particles too), and no bigger, because every
    build clears the whole table (128^3 is 16 MB a step, most of a small scene's step time)."""
    want = 2.0 * max(count, 1) ** (1.0 / 3.0)
    return int(min(256, max(16, 2 ** math.ceil(math.log2(want)))))


@functools.lru_cache(maxsize=None)
def make_slots_build_kernel(precision: str):
    """The seed's grid: each particle takes a slot in its cell with an atomic; overflow is counted."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)

    @wp.kernel(module="unique")
    def fill_slots(x: wp.array(dtype=vec3), lower: vec3, inv_cell: scalar, dims: wp.vec3i,
                   slots_per_cell: int, slot_count: wp.array(dtype=wp.int32),
                   slot_items: wp.array(dtype=wp.int32), dropped: wp.array(dtype=wp.int32)):
        i = wp.tid()
        rel = (x[i] - lower) * inv_cell
        cx = int(wp.floor(rel[0]))
        cy = int(wp.floor(rel[1]))
        cz = int(wp.floor(rel[2]))
        if cx < 0 or cy < 0 or cz < 0 or cx >= dims[0] or cy >= dims[1] or cz >= dims[2]:
            wp.atomic_add(dropped, 0, 1)  # outside the fixed domain: nobody can find it
            return
        cell = (cz * dims[1] + cy) * dims[0] + cx
        slot = wp.atomic_add(slot_count, cell, 1)
        if slot < slots_per_cell:
            slot_items[cell * slots_per_cell + slot] = i
        else:
            wp.atomic_add(dropped, 0, 1)

    return fill_slots


class SortedGrid:
    name = "grid_build[sorted]"

    def __init__(self, count: int, cell_size: float, precision: str, device, hash_dim: int | None = None):
        hash_dim = hash_dim or hash_dim_for(count)
        self.cell_size = float(cell_size)
        # Points of the world's precision: a float32 copy of a float64 world far from the origin
        # rounds by more than a query's margin (1 mm at 9 km) and loses contacts.
        self.grid = wp.HashGrid(hash_dim, hash_dim, hash_dim, device=device,
                                dtype=scalar_type(precision))

    def build(self, x: wp.array):
        self.grid.build(x, self.cell_size)

    @property
    def id(self):
        return self.grid.id

    def dropped(self) -> int:
        return 0

    @property
    def dropped_arr(self):
        return None  # never drops: no counter


class SlotsGrid:
    name = "grid_build[slots]"

    def __init__(self, dims, slots_per_cell: int, lower, cell_size: float, precision: str, device):
        self.dims = tuple(int(d) for d in dims)
        self.slots_per_cell = int(slots_per_cell)
        self.lower = tuple(float(c) for c in lower)
        self.cell_size = float(cell_size)
        self.precision = precision
        self.device = device
        cells = int(np.prod(self.dims))
        self.count = wp.zeros(cells, dtype=wp.int32, device=device)
        self.items = wp.zeros(cells * self.slots_per_cell, dtype=wp.int32, device=device)
        self.dropped_arr = wp.zeros(1, dtype=wp.int32, device=device)
        vec3 = wp.types.vector(3, scalar_type(precision))
        self.lower_vec = vec3(*self.lower)
        self.inv_cell = scalar_type(precision)(1.0 / self.cell_size)
        self.dims_vec = wp.vec3i(*self.dims)

    def build(self, x: wp.array):
        self.count.zero_()
        self.dropped_arr.zero_()
        wp.launch(make_slots_build_kernel(self.precision), dim=len(x),
                  inputs=[x, self.lower_vec, self.inv_cell, self.dims_vec, self.slots_per_cell,
                          self.count, self.items, self.dropped_arr], device=self.device)

    def dropped(self) -> int:
        """Particles left out of the grid at the last build (full cell or outside the domain)."""
        return int(self.dropped_arr.numpy()[0])
