"""The seed's fixed grid (e.g. 64^3 cells x 4 slots filled with atomics), rebuilt from the
positions at the start of every step. Particles that find their cell full, or fall outside the
domain, are invisible to their neighbours; it counts them."""

import functools

import numpy as np
import warp as wp

from ..kernel_args import scalar_type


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
