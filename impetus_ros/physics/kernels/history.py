"""Contact history on the device: each particle's open contacts, each with its tangential spring
and rolling moment, kept from the step a contact starts until the step it opens.

A thread reads and writes only its own particle's entries, so the history is one buffer updated
in place. Both sides of a pair keep their own copy: they start at zero together and are updated
from the same start-of-step state with opposite signs, so they stay each other's negative.
A listed contact's history is at its partner's list entry (``listed``: see contact_history.py);
any other contact is found by its partner's key (see there too). ``ContactSums.used`` carries two
masks: from bit HELD_SHIFT the slots that held a contact when the step began (``held_slots``
reads them from ``held``, not from the keys), below it the slots this step touched. A contact
then looks only at the held slots' keys, a new one takes a slot in neither mask, and ``forget_open`` frees the held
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
        return h.held[i] << HELD_SHIFT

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
    def tangential_force(h: HistoryArgs, i: int, slot: int, found: bool, listed: bool, kept: vec3,
                         n: vec3, vt: vec3, kt: scalar, ct: scalar, cap: scalar, dt: scalar):
        """Cundall-Strack friction: a spring stretched by the tangential slip ``vt`` of the
        contact point, with a dashpot; where its force passes the Coulomb limit ``cap`` the spring
        is shortened to the limit (sliding, no damping). Force on i. ``listed``: ``slot`` is the
        partner's list entry and ``kept`` the spring read from there (the list walk reads it
        early)."""
        xi = vec3(zero, zero, zero)
        if found:
            if listed:
                xi = onto_plane(kept, n)
            else:
                xi = onto_plane(h.spring[slot, i], n)
        xi = xi + vt * dt
        scale, ft = coulomb_capped(xi * (-kt), vt * (-ct), cap)
        xi = xi * scale
        if slot >= 0 and h.update != 0:
            if listed:
                h.pair_spring[slot, i] = xi
            else:
                h.spring[slot, i] = xi
        return ft

    @wp.func
    def no_spring(h: HistoryArgs, i: int, slot: int, listed: bool):
        """Friction is off (rolling resistance keeps the contact's history): the tangential spring
        holds nothing, so a contact friction finds when it is turned on starts from zero."""
        if slot >= 0 and h.update != 0:
            if listed:
                h.pair_spring[slot, i] = vec3(zero, zero, zero)
            else:
                h.spring[slot, i] = vec3(zero, zero, zero)

    @wp.func
    def rolling_moment(h: HistoryArgs, i: int, slot: int, found: bool, listed: bool, kept: vec3,
                       n: vec3, w_rel: vec3, kr: scalar, cr: scalar, cap: scalar, dt: scalar):
        """EPSD rolling resistance (Ai et al. 2011, model C): a rotational spring stretched by
        the relative rolling of the pair, with a dashpot while it holds; its moment is capped at
        ``cap`` = mu_r R* F_n (full mobilisation: it then rolls against a constant moment, no
        damping). Moment on i. ``kept``: as for tangential_force."""
        wt = w_rel - n * wp.dot(w_rel, n)  # twisting about n is not rolling
        m = vec3(zero, zero, zero)
        if found:
            if listed:
                m = onto_plane(kept, n)
            else:
                m = onto_plane(h.roll[slot, i], n)
        m = m - wt * (kr * dt)
        scale, out = coulomb_capped(m, wt * (-cr), cap)
        m = m * scale
        if slot >= 0 and h.update != 0:
            if listed:
                h.pair_roll[slot, i] = m
            else:
                h.roll[slot, i] = m
        return out

    @wp.func
    def forget_open(h: HistoryArgs, i: int, used: int):
        """Free the slots of particle i's contacts that this step did not see (they opened)."""
        touched = used & TOUCHED
        opened = (used >> HELD_SHIFT) & (TOUCHED ^ touched)
        if h.update != 0:
            if opened != 0:
                for k in range(h.slots):
                    if ((opened >> k) & 1) != 0:
                        h.key[k, i] = FREE
            if touched != (used >> HELD_SHIFT):  # the slots it touched are the ones held now
                h.held[i] = touched

    return history_slot, tangential_force, rolling_moment, forget_open, held_slots, no_spring


@functools.lru_cache(maxsize=None)
def make_carry_kernel(precision: str, rolling: bool):
    """The neighbour list was rebuilt into (fresh_count, fresh_items): move every listed contact's
    history from its partner's old entry to its new one (and a keyed pair contact of a particle
    whose list now holds the partner there; the other way for a particle that no longer fits its
    list), then take the new list as the list. Runs where ``stale`` is up, like the rebuild."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    zero = scalar(0.0)
    ROLLING = rolling
    HistoryArgs = arg_structs(precision).history

    @wp.func
    def entry_of(items: wp.array2d(dtype=wp.int32), i: int, n: int, j: int):
        """Where partner j is in particle i's list of n entries; -1 if not there."""
        found = int(-1)
        for a in range(n):
            if items[a, i] == j:
                found = a
                break
        return found

    @wp.kernel(module="unique")
    def carry_pair_history(stale: wp.array(dtype=wp.int32), entries: int, count: wp.array(dtype=wp.int32),
                           items: wp.array2d(dtype=wp.int32), fresh_count: wp.array(dtype=wp.int32),
                           fresh_items: wp.array2d(dtype=wp.int32), h: HistoryArgs):
        if stale[0] == 0:
            return
        i = wp.tid()
        n_old = count[i]
        n_new = fresh_count[i]
        held = int(0)  # old entries holding a contact
        if n_old <= entries:
            held = h.pair_held[i]
        else:
            n_old = 0  # it walked the grid: its pair contacts are keyed
        new_held = int(0)
        if n_new <= entries:
            # Each held value goes to its partner's new entry; one still to be moved is picked up
            # before it is written over (a chain: the move is a partial permutation, in place).
            moved = int(0)
            for b in range(n_old):
                if ((held >> b) & 1) != 0 and ((moved >> b) & 1) == 0:
                    moved = moved | (1 << b)
                    p = int(b)
                    cs = h.pair_spring[b, i]
                    cr = vec3(zero, zero, zero)
                    if wp.static(ROLLING):
                        cr = h.pair_roll[b, i]
                    going = int(1)
                    while going != 0:
                        going = int(0)
                        dst = entry_of(fresh_items, i, n_new, items[p, i])
                        if dst >= 0:  # else the pair is no candidate any more: it opened
                            ns = cs
                            nr = cr
                            chained = ((held >> dst) & 1) != 0 and ((moved >> dst) & 1) == 0
                            if chained:
                                moved = moved | (1 << dst)
                                ns = h.pair_spring[dst, i]
                                if wp.static(ROLLING):
                                    nr = h.pair_roll[dst, i]
                            h.pair_spring[dst, i] = cs
                            if wp.static(ROLLING):
                                h.pair_roll[dst, i] = cr
                            new_held = new_held | (1 << dst)
                            if chained:
                                cs = ns
                                cr = nr
                                p = dst
                                going = int(1)
            # a pair contact kept by key (it walked the grid, or a saved world from before the
            # list held them) moves to its partner's entry
            keyed = int(0)
            for k in range(h.slots):
                if h.key[k, i] >= 0:
                    keyed = keyed | (1 << k)
            if keyed != 0:
                for a in range(n_new):
                    if ((new_held >> a) & 1) == 0:
                        j = fresh_items[a, i]
                        for k in range(h.slots):
                            if ((keyed >> k) & 1) != 0:
                                if h.key[k, i] == j:
                                    h.pair_spring[a, i] = h.spring[k, i]
                                    if wp.static(ROLLING):
                                        h.pair_roll[a, i] = h.roll[k, i]
                                    h.key[k, i] = FREE
                                    h.held[i] = h.held[i] ^ (1 << k)
                                    keyed = keyed ^ (1 << k)
                                    new_held = new_held | (1 << a)
                                    break
            for a in range(n_new):
                items[a, i] = fresh_items[a, i]
        else:  # more candidates than the list holds: it walks the grid, its contacts keyed
            for b in range(n_old):
                if ((held >> b) & 1) != 0:
                    slot = int(-1)
                    for k in range(h.slots):
                        if h.key[k, i] == FREE:
                            slot = k
                            break
                    if slot >= 0:
                        h.key[slot, i] = items[b, i]
                        h.held[i] = h.held[i] | (1 << slot)
                        h.spring[slot, i] = h.pair_spring[b, i]
                        if wp.static(ROLLING):
                            h.roll[slot, i] = h.pair_roll[b, i]
                    else:
                        wp.atomic_add(h.full, 0, 1)
        count[i] = n_new
        h.pair_held[i] = new_held

    return carry_pair_history
