"""Particle state kept in the grid's cell order, so a step's reads are coalesced.

The step gathers every neighbour's state. In scene order (or once a flow has mixed the grains)
the 32 threads of a warp read 32 scattered places, each costing a whole memory sector (on an
H100 86% of the step's sectors were such excess). Permuting the loose particles' state into the
order of the neighbour list's grid buckets (a stable sort by bucket) puts neighbours next to each
other in memory: thread i handles the particle in slot i, its own reads are contiguous with its
warp's, and its neighbours' are nearby.

``ids[slot]`` names the particle each slot holds; the World answers every question in particle
order through it, so the permutation never shows outside. The bodies' spheres stay where they are
(after the loose particles): the body passes address them by index.
"""
import functools

import numpy as np
import warp as wp

from ..kernel_args import scalar_type
from .buckets import make_bucket_funcs


def slots_of(ids: np.ndarray) -> np.ndarray:
    """The inverse of a storage order: slots_of(ids)[k] is the slot holding particle k."""
    inverse = np.empty(len(ids), dtype=np.int64)
    inverse[ids] = np.arange(len(ids))
    return inverse


@functools.lru_cache(maxsize=None)
def make_order_kernels(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    quat = wp.types.quaternion(scalar)
    cell_of, bucket_of, _ = make_bucket_funcs(precision)

    @wp.kernel(module="unique")
    def bucket_keys(x: wp.array(dtype=vec3), inv_cell: scalar, dims: wp.array(dtype=wp.vec3i),
                    key: wp.array(dtype=wp.int32), slot: wp.array(dtype=wp.int32)):
        i = wp.tid()  # a loose particle (the spheres keep their slots)
        key[i] = bucket_of(cell_of(x[i], inv_cell), dims[0])
        slot[i] = i

    @wp.kernel(module="unique")
    def gather_state(order: wp.array(dtype=wp.int32), count: int,
                     x: wp.array(dtype=vec3), v: wp.array(dtype=vec3), w: wp.array(dtype=vec3),
                     q: wp.array(dtype=quat), nc: wp.array(dtype=wp.int32),
                     x_out: wp.array(dtype=vec3), v_out: wp.array(dtype=vec3),
                     w_out: wp.array(dtype=vec3), q_out: wp.array(dtype=quat),
                     nc_out: wp.array(dtype=wp.int32)):
        s = wp.tid()
        o = s
        if s < count:
            o = order[s]
        x_out[s] = x[o]
        v_out[s] = v[o]
        w_out[s] = w[o]
        q_out[s] = q[o]
        nc_out[s] = nc[o]

    def gather_of(dtype):
        """dst[s] = src[order[s]] for the loose particles, src[s] for the bodies' spheres."""
        @wp.kernel(module="unique")
        def gather(order: wp.array(dtype=wp.int32), count: int, src: wp.array(dtype=dtype),
                   dst: wp.array(dtype=dtype)):
            s = wp.tid()
            o = s
            if s < count:
                o = order[s]
            dst[s] = src[o]
        return gather

    gather_scalars, gather_ints = gather_of(scalar), gather_of(wp.int32)

    @wp.kernel(module="unique")
    def gather_ids(order: wp.array(dtype=wp.int32), ids: wp.array(dtype=wp.int32),
                   ids_out: wp.array(dtype=wp.int32)):
        s = wp.tid()
        ids_out[s] = ids[order[s]]

    @wp.kernel(module="unique")
    def new_slot_of(order: wp.array(dtype=wp.int32), new_of_old: wp.array(dtype=wp.int32)):
        s = wp.tid()
        new_of_old[order[s]] = s

    @wp.kernel(module="unique")
    def to_particle_order(ids: wp.array(dtype=wp.int32), x: wp.array(dtype=vec3),
                          v: wp.array(dtype=vec3), q: wp.array(dtype=quat),
                          r: wp.array(dtype=scalar), x_out: wp.array(dtype=vec3),
                          v_out: wp.array(dtype=vec3), q_out: wp.array(dtype=quat),
                          r_out: wp.array(dtype=scalar)):
        s = wp.tid()
        k = ids[s]
        x_out[k] = x[s]
        v_out[k] = v[s]
        q_out[k] = q[s]
        r_out[k] = r[s]

    return bucket_keys, gather_state, gather_scalars, gather_ints, gather_ids, new_slot_of, to_particle_order


class CellOrder:
    """The permutation of the loose particles and what applies it (see the module docstring)."""

    def __init__(self, count: int, total: int, precision: str, device):
        self.count, self.total = int(count), int(total)
        self.precision, self.device = precision, device
        (self._keys_of, self._gather_state, self._gather_scalars, self._gather_ints, self._gather_ids,
         self._new_slot_of, self._to_particle_order) = make_order_kernels(precision)
        self._keys = wp.zeros(2 * self.count, dtype=wp.int32, device=device)
        self._order = wp.zeros(2 * self.count, dtype=wp.int32, device=device)
        self.ids = wp.array(np.arange(self.count, dtype=np.int32), device=device)
        self._ids_next = wp.zeros_like(self.ids)
        # the last apply's renaming: old slot k is now slot new_of_old[k] (what names slots renames by it)
        self.new_of_old = wp.zeros(max(self.count, 1), dtype=wp.int32, device=device)
        # per dtype, where a per-particle array is gathered before it is copied back (int32: made
        # when one is first gathered)
        scalar = scalar_type(precision)
        self._scratch = {scalar: wp.zeros(max(self.total, 1), dtype=scalar, device=device)}
        self.permuted = False  # False: slot k holds particle k
        self._slot_of_id = None  # host copy of the inverse, made when first asked for
        self._out = None

    def restore(self, permuted: bool):
        """The ids were written back (a saved world): whether they are a permutation yet."""
        self.permuted = bool(permuted)
        self._slot_of_id = None

    def reset(self):
        self.ids.assign(np.arange(self.count, dtype=np.int32))
        self.permuted = False
        self._slot_of_id = None

    @property
    def slot_of_id(self):
        """Host: slot_of_id[k] is the slot particle k is in; None while in particle order. Read
        from the device when first asked for after a permutation (the step never needs it)."""
        if not self.permuted:
            return None
        if self._slot_of_id is None:
            self._slot_of_id = slots_of(self.ids.numpy())
        return self._slot_of_id

    @property
    def order(self) -> wp.array:
        """The last ``apply``'s permutation: new slot s holds old slot order[s] (first count)."""
        return self._order

    def apply(self, grid, src, dst, arrays: list):
        """Permute state ``src`` into ``dst`` in the bucket order of ``grid`` (a BucketGrid; ties
        keep their slot order), and each per-particle array of ``arrays`` (the world's scalar or
        int32) in place."""
        n, dev = self.count, self.device
        wp.launch(self._keys_of, dim=n, inputs=[src.x, grid.inv_cell, grid.dims, self._keys,
                                                self._order], device=dev)
        wp.utils.radix_sort_pairs(self._keys, self._order, n)
        wp.launch(self._gather_state, dim=self.total, inputs=[
            self._order, n, src.x, src.v, src.w, src.q, src.ncontact,
            dst.x, dst.v, dst.w, dst.q, dst.ncontact], device=dev)
        for a in arrays:
            kernel = self._gather_ints if a.dtype == wp.int32 else self._gather_scalars
            scratch = self._scratch.get(a.dtype)
            if scratch is None:
                scratch = self._scratch[a.dtype] = wp.zeros(max(self.total, 1), dtype=a.dtype, device=dev)
            wp.launch(kernel, dim=self.total, inputs=[self._order, n, a, scratch], device=dev)
            wp.copy(a, scratch, count=self.total)
        wp.launch(self._gather_ids, dim=n, inputs=[self._order, self.ids, self._ids_next], device=dev)
        wp.launch(self._new_slot_of, dim=n, inputs=[self._order, self.new_of_old], device=dev)
        self.ids, self._ids_next = self._ids_next, self.ids
        self.permuted = True
        self._slot_of_id = None

    def in_particle_order(self, x, v, q, r) -> dict:
        """The loose particles' position, velocity, orientation and radius in particle order
        (copies on the device, valid until the next call)."""
        if self._out is None:
            self._out = [wp.empty(self.count, dtype=a.dtype, device=self.device) for a in (x, v, q, r)]
        wp.launch(self._to_particle_order, dim=self.count,
                  inputs=[self.ids, x, v, q, r, *self._out], device=self.device)
        return dict(zip(("position", "velocity", "orientation", "radius"), self._out))
