"""World.stats()'s particle sums, reduced on the device.

Copying a million particles' state to the host for four numbers cost ~0.2 s on a CPU host and
blocked whoever asked (sim_node's /diagnostics, once a second). One launch here reads the state
where it lies and leaves five numbers to copy back. Storage order does not matter: sums and maxima
are the same in any order (up to the last bits of a float64 sum: the threads' partial sums are
added atomically, in whatever order they finish on a GPU).
"""
from __future__ import annotations

from typing import Any

import numpy as np
import warp as wp

# Each thread folds every THREADS-th slot, then adds its partial sums once: a few thousand
# atomics on one address instead of one per particle; neighbouring threads read neighbouring slots.
THREADS = 4096


@wp.kernel
def sum_particles(x: wp.array(dtype=Any), v: wp.array(dtype=Any), w: wp.array(dtype=Any),
                  inv_mass: wp.array(dtype=Any), inv_inertia: wp.array(dtype=Any),
                  ncontact: wp.array(dtype=wp.int32), penetration: wp.array(dtype=Any),
                  gravity: wp.vec3d, n_loose: int, n_all: int, count_mask: int, threads: int,
                  sums: wp.array(dtype=wp.float64)):
    """sums: kinetic (translation + rotation) and potential energy of the loose particles (the
    bodies' own are summed from their state), then over all (body spheres too) the fastest speed,
    the deepest penetration and the contacts (a count is exact in a float64 up to 2^53). A body
    sphere's velocity is its body's rigid motion at its centre (v + w x r): the fastest sphere is
    the body's fastest point that can touch anything."""
    t = wp.tid()
    ke = wp.float64(0.0)
    pe = wp.float64(0.0)
    vmax = wp.float64(0.0)
    pen = wp.float64(0.0)
    contacts = int(0)
    for i in range(t, n_all, threads):
        pen = wp.max(pen, wp.float64(penetration[i]))
        contacts += ncontact[i] & count_mask
        vi = v[i]
        v2 = wp.float64(0.0)
        for k in range(3):
            v2 += wp.float64(vi[k]) * wp.float64(vi[k])
        vmax = wp.max(vmax, wp.sqrt(v2))
        if i < n_loose:
            m = wp.float64(1.0) / wp.float64(inv_mass[i])
            inertia = wp.float64(1.0) / wp.float64(inv_inertia[i])
            wi = w[i]
            xi = x[i]
            w2 = wp.float64(0.0)
            xg = wp.float64(0.0)
            for k in range(3):
                w2 += wp.float64(wi[k]) * wp.float64(wi[k])
                xg += wp.float64(xi[k]) * gravity[k]
            ke += wp.float64(0.5) * (m * v2 + inertia * w2)
            pe -= m * xg
    wp.atomic_add(sums, 0, ke)
    wp.atomic_add(sums, 1, pe)
    wp.atomic_max(sums, 2, vmax)
    wp.atomic_max(sums, 3, pen)
    wp.atomic_add(sums, 4, wp.float64(contacts))


class ParticleSums:
    """Buffers for one world's sums (allocated once)."""

    def __init__(self, device):
        self.device = device
        self.sums = wp.zeros(5, dtype=wp.float64, device=device)

    def eval(self, x, v, w, inv_mass, inv_inertia, ncontact, penetration, gravity: np.ndarray,
             n_loose: int, n_all: int, count_mask: int) -> dict:
        self.sums.zero_()
        if n_all:
            threads = min(THREADS, n_all)
            wp.launch(sum_particles, dim=threads, device=self.device,
                      inputs=[x, v, w, inv_mass, inv_inertia, ncontact, penetration,
                              wp.vec3d(*(float(g) for g in gravity)), n_loose, n_all,
                              int(count_mask), threads, self.sums])
        ke, pe, vmax, pen, contacts = (float(s) for s in self.sums.numpy())  # the one read
        return {"kinetic_energy": ke, "potential_energy": pe, "max_speed": vmax,
                "max_penetration": pen, "contacts": int(contacts)}
