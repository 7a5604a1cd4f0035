"""The seed project's own method, kept selectable beside the production path: the impulse
solver's normal law and the fixed slots grid's 27-cell walk (neighbours/slots.py builds it)."""

from typing import Any

import warp as wp

from ..kernel_args import arg_structs, scalar_type
from .flags import HELD, RELEASE_END

# fraction of an overlap the separating velocity removes per step (Baumgarte bias)
BAUMGARTE = 0.2


@wp.func
def impulse_normal(vn: Any, delta: Any, m_eff: Any, share: Any, e: Any, dt: Any, v_cap: Any,
                   v_rest: Any):
    """The normal impulse per unit mass-share and the HELD flag: leave at -e * vn (restitution,
    at any impact speed), and at least at a fraction of the overlap per step (Baumgarte bias):
    without it a single Jacobi pass cannot carry a pile's weight and every layer sinks into the
    one below. Only the bias, which releases overlaps, is capped at v_cap."""
    zero = type(vn)(0.0)
    fn = zero
    flags = int(0)
    ee = e
    if -vn < v_rest:  # resting contact: no bounce from gravity's own velocity
        ee = zero
    bias = type(vn)(BAUMGARTE) * delta / dt
    target = wp.max(-ee * vn, wp.min(bias, v_cap))
    if target > vn:
        fn = (target - vn) * m_eff / share
    if bias > type(vn)(RELEASE_END) * v_cap:
        flags = flags | HELD
    return fn, flags


def make_slots_walk(precision: str, add_neighbour, same_body):
    """slots_neighbours(me, src, law, hist, nbr, slots, bod, sums, rec) -> sums: every touching
    neighbour the slots grid holds (``add_neighbour`` and ``same_body``: the step kernel's)."""
    structs = arg_structs(precision)
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    zero = scalar(0.0)
    Particle, ParticleArgs, ContactLaw = structs.particle, structs.particles, structs.law
    NeighbourArgs, SlotArgs, BodyArgs = structs.neighbours, structs.slots, structs.bodies
    ContactSums, PairRecord, HistoryArgs = structs.sums, structs.pairs, structs.history

    @wp.func
    def slots_neighbours(me: Particle, src: ParticleArgs, law: ContactLaw, hist: HistoryArgs,
                         nbr: NeighbourArgs, slots: SlotArgs, bod: BodyArgs, sums: ContactSums,
                         rec: PairRecord):
        out = sums
        i = me.i
        none = vec3(zero, zero, zero)  # no list entry: no history kept there
        rel = (me.x - slots.lower) * slots.inv_cell
        cx = int(wp.floor(rel[0]))
        cy = int(wp.floor(rel[1]))
        cz = int(wp.floor(rel[2]))
        # One flat loop over the 27 cells (27 > Warp's unroll limit, so it stays a loop: three
        # nested 3-loops would be unrolled into 27 inlined copies of the contact code).
        for c in range(27):
            gx = cx + c % 3 - 1
            gy = cy + (c // 3) % 3 - 1
            gz = cz + c // 9 - 1
            if (gx >= 0 and gy >= 0 and gz >= 0 and gx < slots.dims[0]
                    and gy < slots.dims[1] and gz < slots.dims[2]):
                cell = (gz * slots.dims[1] + gy) * slots.dims[0] + gx
                filled = wp.min(slots.count[cell], slots.per_cell)
                for s in range(filled):
                    j = slots.items[cell * slots.per_cell + s]
                    if j != i and not same_body(j, me.body, bod):
                        out = add_neighbour(me, j, src, law, hist, out, rec, -1, none, none)
        return out

    return slots_neighbours
