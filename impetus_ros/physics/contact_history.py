"""Each particle's open contacts, kept on the device from step to step (kernels/history.py uses
them): the tangential spring of friction and the moment of rolling resistance.

With a neighbour list, a contact with a listed partner keeps its history at the partner's list
entry: entry s of particle i at [s, i] of ``pair_spring`` / ``pair_roll``, bit s of
``pair_held[i]`` telling whether it touched at the last step. The step then finds it with no
search, and a warp reads it coalesced (its threads walk entry s together). When the list is
rebuilt, ``carry_pair_history`` (kernels/history.py) moves each spring to its partner's new entry.
Everything else (planes, colliders, the partners of a particle with more candidates than its list
holds, every contact without a list) is keyed.

A particle has ``slots`` keyed entries; entry k of particle i is at [k, i] (2-D: more than 2^31
entries in all stay addressable, and neighbouring threads read neighbouring entries). Its key
names the partner: the partner's storage slot (>= 0: particles and bodies' spheres), -2 - p for
plane p, -2 - planes - c for collider c, -1 for a free entry; bit k of ``held[i]`` is set while
entry k's key is not free. The cell order permutes the loose particles' storage slots:
``permute`` moves both kinds of entry with them and renames every key that names one (the list
renames its own entries), so a contact keeps its spring through any number of reorders and
rebuilds.
"""

import functools

import numpy as np
import warp as wp

from .kernel_args import fill, scalar_type

# Contacts a particle keeps history for: a sphere among equal ones touches at most 12, plus walls.
# A contact past these has no spring that step and is counted (``overflowed``).
HISTORY_SLOTS = 12
MAX_SLOTS = 15  # the step keeps two masks of slots in one int32 (kernels/history.py)
MAX_ENTRIES = 32  # list entries: one bit each in pair_held's int32
FREE = -1


@functools.lru_cache(maxsize=None)
def make_permute_kernel(precision: str):
    vec3 = wp.types.vector(3, scalar_type(precision))

    @wp.kernel(module="unique")
    def gather(order: wp.array(dtype=wp.int32), new_of_old: wp.array(dtype=wp.int32), count: int,
               slots: int, rolling: int, key: wp.array2d(dtype=wp.int32),
               spring: wp.array2d(dtype=vec3), roll: wp.array2d(dtype=vec3), held: wp.array(dtype=wp.int32),
               key_out: wp.array2d(dtype=wp.int32), spring_out: wp.array2d(dtype=vec3),
               roll_out: wp.array2d(dtype=vec3), held_out: wp.array(dtype=wp.int32), entries: int,
               pair_spring: wp.array2d(dtype=vec3), pair_roll: wp.array2d(dtype=vec3),
               pair_held: wp.array(dtype=wp.int32), pair_spring_out: wp.array2d(dtype=vec3),
               pair_roll_out: wp.array2d(dtype=vec3), pair_held_out: wp.array(dtype=wp.int32)):
        s = wp.tid()  # the new slot; bodies' spheres (>= count) keep theirs
        o = s
        if s < count:
            o = order[s]
        for k in range(slots):
            partner = key[k, o]
            if partner >= 0 and partner < count:
                partner = new_of_old[partner]
            key_out[k, s] = partner
            spring_out[k, s] = spring[k, o]
            if rolling != 0:
                roll_out[k, s] = roll[k, o]
        held_out[s] = held[o]
        if entries > 0:  # list entries name partners through the list, which is renamed itself
            pair_held_out[s] = pair_held[o]
            for k in range(entries):
                pair_spring_out[k, s] = pair_spring[k, o]
                if rolling != 0:
                    pair_roll_out[k, s] = pair_roll[k, o]

    return gather


class ContactHistory:
    """``entries``: the neighbour list's entries a particle (0: no list, every contact keyed)."""

    def __init__(self, total: int, precision: str, device, rolling: bool, slots: int = HISTORY_SLOTS,
                 entries: int = 0):
        if not 1 <= slots <= MAX_SLOTS:
            raise ValueError(f"contact history: {slots} slots a particle, the step keeps 1 to {MAX_SLOTS}")
        if not 0 <= entries <= MAX_ENTRIES:
            raise ValueError(f"contact history: {entries} list entries a particle, the step keeps 0 to {MAX_ENTRIES}")
        self.total, self.slots, self.rolling = int(total), int(slots), bool(rolling)
        self.entries = int(entries) if self.total else 0
        self.precision, self.device = precision, device
        vec3 = wp.types.vector(3, scalar_type(precision))
        shape = (self.slots, max(self.total, 1))
        self.key = wp.full(shape, FREE, dtype=wp.int32, device=device)
        # bit k: slot k's key is not free (the step reads this, not every key)
        self.held = wp.zeros(max(self.total, 1), dtype=wp.int32, device=device)
        self.spring = wp.zeros(shape, dtype=vec3, device=device)
        self.roll = wp.zeros(shape if rolling else (1, 1), dtype=vec3, device=device)
        listed = (self.entries, self.total) if self.entries else (1, 1)
        self.pair_spring = wp.zeros(listed, dtype=vec3, device=device)
        self.pair_roll = wp.zeros(listed if rolling else (1, 1), dtype=vec3, device=device)
        self.pair_held = wp.zeros(self.total if self.entries else 1, dtype=wp.int32, device=device)
        self.full = wp.zeros(1, dtype=wp.int32, device=device)

    @property
    def arrays(self) -> tuple:
        return self.key, self.spring, self.roll, self.held, self.pair_spring, self.pair_roll, self.pair_held

    @property
    def nbytes(self) -> int:
        return sum(a.capacity for a in self.arrays)

    def reset(self):
        self.key.fill_(FREE)
        for a in self.arrays[1:]:
            a.zero_()
        self.full.zero_()

    def held_from_keys(self):
        """``held`` again from the keys (after they were written from the host)."""
        taken = (self.key.numpy() != FREE).astype(np.int64)
        bits = (taken << np.arange(self.slots, dtype=np.int64)[:, None]).sum(axis=0)
        self.held.assign(bits.astype(np.int32))

    def kernel_args(self, struct_type, update: bool = True):
        """The step's HistoryArgs; ``update`` False: the step reads the history and changes
        nothing (a dry run)."""
        return fill(struct_type, key=self.key, held=self.held, spring=self.spring, roll=self.roll, slots=self.slots,
                    pair_spring=self.pair_spring, pair_roll=self.pair_roll, pair_held=self.pair_held,
                    update=int(update), full=self.full)

    def permute(self, order: wp.array, new_of_old: wp.array, count: int):
        """The loose particles moved: new slot s holds what old slot ``order[s]`` held (s < count),
        old slot k is now ``new_of_old[k]``."""
        out = [wp.zeros_like(a) for a in self.arrays]  # (a placeholder array too: a saved world holds it)
        wp.launch(make_permute_kernel(self.precision), dim=self.total, inputs=[
            order, new_of_old, count, self.slots, int(self.rolling), *self.arrays[:4], *out[:4],
            self.entries, *self.arrays[4:], *out[4:]], device=self.device)
        for mine, new in zip(self.arrays, out):  # recorded launches keep these arrays
            wp.copy(mine, new)

    def overflowed(self) -> int:
        """Contacts that found no free entry since the last reset (each step counts each again)."""
        return int(self.full.numpy()[0])

    def open_contacts(self, items: np.ndarray | None = None) -> dict:
        """Host copy (not a view, on the CPU either), for tests and diagnostics:
        {(particle slot, key): (spring, roll)}. ``items``: the neighbour list's entries ([entry,
        particle]: the listed contacts' partners), needed where the list holds histories."""
        key = self.key.numpy()
        spring = self.spring.numpy().copy()
        roll = self.roll.numpy().copy() if self.rolling else None
        out = {}
        for k, i in zip(*np.nonzero(key != FREE)):
            out[(int(i), int(key[k, i]))] = (spring[k, i], None if roll is None else roll[k, i])
        if self.entries:
            held = self.pair_held.numpy().astype(np.uint32)
            bits = (held[None, :] >> np.arange(self.entries, dtype=np.uint32)[:, None]) & 1
            pair_spring = self.pair_spring.numpy().copy()
            pair_roll = self.pair_roll.numpy().copy() if self.rolling else None
            for s, i in zip(*np.nonzero(bits)):
                out[(int(i), int(items[s, i]))] = (pair_spring[s, i],
                                                    None if pair_roll is None else pair_roll[s, i])
        return out
