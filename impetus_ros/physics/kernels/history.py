"""Contact history on the device: each particle's open contacts, each with its tangential spring
and rolling moment, kept from the step a contact starts until the step it opens.

A thread reads and writes only its own particle's entries, so the history is one buffer updated
in place. Both sides of a pair keep their own copy: they start at zero together and are updated
from the same start-of-step state with opposite signs, so they stay each other's negative.
A contact is found by its partner's key (see ``contact_history.py``). ``ContactSums.used`` carries
two masks: from bit HELD_SHIFT the slots that held a contact when the step began (``held_slots``
reads the keys once a step), below it the slots this step touched. A contact then looks only at
the held slots' keys, a new one takes a slot in neither mask, and ``forget_open`` frees the held
slots this step did not touch, without reading a key again.
"""

import functools

import warp as wp

from ..kernel_args import arg_structs, scalar_type

FREE = wp.constant(-1)
HELD_SHIFT = wp.constant(16)  # ContactHistory keeps slots <= 15: both masks fit a positive int32
TOUCHED = wp.constant((1 << 16) - 1)


@functools.lru_cache(maxsize=None)
def make_history_funcs(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    zero = scalar(0.0)
    HistoryArgs = arg_structs(precision).history

    @wp.func
    def held_slots(h: HistoryArgs, i: int):
        """``used`` at the start of particle i's step: the slots holding a contact, from bit
        HELD_SHIFT; none touched yet."""
        held = int(0)
        for k in range(h.slots):
            if h.key[k, i] != FREE:
                held = held | (1 << (k + HELD_SHIFT))
        return held

    @wp.func
    def history_slot(h: HistoryArgs, i: int, key: int, used: int):
        """(slot, found, used): the slot holding particle i's contact with ``key``, or a free one
        for a new contact (-1 when none is free: the contact then has no history this step)."""
        held = used >> HELD_SHIFT
        slot = int(-1)
        for k in range(h.slots):
            if ((held >> k) & 1) != 0:
                if h.key[k, i] == key:
                    slot = k
                    break
        found = slot >= 0
        if not found:
            taken = held | (used & TOUCHED)
            for k in range(h.slots):
                if ((taken >> k) & 1) == 0:
                    slot = k
                    break
            if slot >= 0:
                if h.update != 0:
                    h.key[slot, i] = key
            elif h.update != 0:
                wp.atomic_add(h.full, 0, 1)
        if slot >= 0:
            used = used | (1 << slot)
        return slot, found, used

    @wp.func
    def onto_plane(v: vec3, n: vec3):
        """``v`` turned into the plane normal to ``n``, keeping its length (the contact plane
        turns as the pair rolls: the stored spring turns with it)."""
        t = v - n * wp.dot(v, n)
        lt = wp.length(t)
        lv = wp.length(v)
        if lt > scalar(1.0e-30):
            return t * (lv / lt)
        return vec3(zero, zero, zero)

    @wp.func
    def coulomb_capped(elastic: vec3, dashpot: vec3, cap: scalar):
        """(scale, total) of a spring-dashpot limited to ``cap``: past it the stored spring is
        shortened by ``scale`` to the limit and the total is the limit, undamped (sliding or
        fully mobilised rolling); else the spring holds (scale 1) and the total, dashpot
        included, is capped."""
        size = wp.length(elastic)
        if size > cap:
            scale = cap / size
            return scale, elastic * scale
        total = elastic + dashpot
        t = wp.length(total)
        if t > cap:
            total = total * (cap / t)
        return scalar(1.0), total

    @wp.func
    def tangential_force(h: HistoryArgs, i: int, slot: int, found: bool, n: vec3, vt: vec3,
                         kt: scalar, ct: scalar, cap: scalar, dt: scalar):
        """Cundall-Strack friction: a spring stretched by the tangential slip ``vt`` of the
        contact point, with a dashpot; where its force passes the Coulomb limit ``cap`` the spring
        is shortened to the limit (sliding, no damping). Force on i."""
        xi = vec3(zero, zero, zero)
        if found:
            xi = onto_plane(h.spring[slot, i], n)
        xi = xi + vt * dt
        scale, ft = coulomb_capped(xi * (-kt), vt * (-ct), cap)
        xi = xi * scale
        if slot >= 0 and h.update != 0:
            h.spring[slot, i] = xi
        return ft

    @wp.func
    def rolling_moment(h: HistoryArgs, i: int, slot: int, found: bool, n: vec3, w_rel: vec3,
                       kr: scalar, cr: scalar, cap: scalar, dt: scalar):
        """EPSD rolling resistance (Ai et al. 2011, model C): a rotational spring stretched by
        the relative rolling of the pair, with a dashpot while it holds; its moment is capped at
        ``cap`` = mu_r R* F_n (full mobilisation: it then rolls against a constant moment, no
        damping). Moment on i."""
        wt = w_rel - n * wp.dot(w_rel, n)  # twisting about n is not rolling
        m = vec3(zero, zero, zero)
        if found:
            m = onto_plane(h.roll[slot, i], n)
        m = m - wt * (kr * dt)
        scale, out = coulomb_capped(m, wt * (-cr), cap)
        m = m * scale
        if slot >= 0 and h.update != 0:
            h.roll[slot, i] = m
        return out

    @wp.func
    def forget_open(h: HistoryArgs, i: int, used: int):
        """Free the slots of particle i's contacts that this step did not see (they opened)."""
        touched = used & TOUCHED
        opened = (used >> HELD_SHIFT) & (TOUCHED ^ touched)
        if h.update != 0 and opened != 0:
            for k in range(h.slots):
                if ((opened >> k) & 1) != 0:
                    h.key[k, i] = FREE

    return history_slot, tangential_force, rolling_moment, forget_open, held_slots
