"""Each particle's open contacts, kept on the device from step to step (kernels/history.py uses
them): the tangential spring of friction and the moment of rolling resistance.

A particle has ``slots`` entries; entry k of particle i is at [k, i] (2-D: more than 2^31 entries
in all stay addressable, and neighbouring threads read neighbouring entries). Its key names the
partner: the partner's storage slot (>= 0: particles and bodies' spheres), -2 - p for plane p,
-2 - planes - c for collider c, -1 for a free entry. The cell order permutes the loose particles'
storage slots; ``permute`` moves their entries with them and renames every key that names one, so
a contact keeps its spring through any number of reorders and neighbour-list rebuilds (the list
only finds candidates: the history is keyed by partner, not by list position).
"""

import functools

import numpy as np
import warp as wp

from .kernel_args import fill, scalar_type

# Contacts a particle keeps history for: a sphere among equal ones touches at most 12, plus walls.
# A contact past these has no spring that step and is counted (``overflowed``).
HISTORY_SLOTS = 12
MAX_SLOTS = 15  # the step keeps two masks of slots in one int32 (kernels/history.py)
FREE = -1


@functools.lru_cache(maxsize=None)
def make_permute_kernels(precision: str):
    vec3 = wp.types.vector(3, scalar_type(precision))

    @wp.kernel(module="unique")
    def new_slot_of(order: wp.array(dtype=wp.int32), new_of_old: wp.array(dtype=wp.int32)):
        s = wp.tid()
        new_of_old[order[s]] = s

    @wp.kernel(module="unique")
    def gather(order: wp.array(dtype=wp.int32), new_of_old: wp.array(dtype=wp.int32), count: int,
               slots: int, rolling: int, key: wp.array2d(dtype=wp.int32),
               spring: wp.array2d(dtype=vec3), roll: wp.array2d(dtype=vec3),
               key_out: wp.array2d(dtype=wp.int32), spring_out: wp.array2d(dtype=vec3),
               roll_out: wp.array2d(dtype=vec3)):
        s = wp.tid()  # the new slot; bodies' spheres (>= count) keep theirs
        o = s
        if s < count:
            o = order[s]
        for k in range(slots):
            held = key[k, o]
            if held >= 0 and held < count:
                held = new_of_old[held]
            key_out[k, s] = held
            spring_out[k, s] = spring[k, o]
            if rolling != 0:
                roll_out[k, s] = roll[k, o]

    return new_slot_of, gather


class ContactHistory:
    def __init__(self, total: int, precision: str, device, rolling: bool, slots: int = HISTORY_SLOTS):
        if not 1 <= slots <= MAX_SLOTS:
            raise ValueError(f"contact history: {slots} slots a particle, the step keeps 1 to {MAX_SLOTS}")
        self.total, self.slots, self.rolling = int(total), int(slots), bool(rolling)
        self.precision, self.device = precision, device
        vec3 = wp.types.vector(3, scalar_type(precision))
        shape = (self.slots, max(self.total, 1))
        self.key = wp.full(shape, FREE, dtype=wp.int32, device=device)
        self.spring = wp.zeros(shape, dtype=vec3, device=device)
        self.roll = wp.zeros(shape if rolling else (1, 1), dtype=vec3, device=device)
        self.full = wp.zeros(1, dtype=wp.int32, device=device)

    @property
    def nbytes(self) -> int:
        return sum(a.capacity for a in (self.key, self.spring, self.roll))

    def reset(self):
        self.key.fill_(FREE)
        self.spring.zero_()
        self.roll.zero_()
        self.full.zero_()

    def kernel_args(self, struct_type, update: bool = True):
        """The step's HistoryArgs; ``update`` False: the step reads the history and changes
        nothing (a dry run)."""
        return fill(struct_type, key=self.key, spring=self.spring, roll=self.roll, slots=self.slots,
                    update=int(update), full=self.full)

    def permute(self, order: wp.array, count: int):
        """The loose particles moved: new slot s holds what old slot ``order[s]`` held (s < count)."""
        new_slot_of, gather = make_permute_kernels(self.precision)
        new_of_old = wp.empty(max(count, 1), dtype=wp.int32, device=self.device)
        wp.launch(new_slot_of, dim=count, inputs=[order, new_of_old], device=self.device)
        out = [wp.empty_like(a) for a in (self.key, self.spring, self.roll)]
        wp.launch(gather, dim=self.total, inputs=[order, new_of_old, count, self.slots,
                                                  int(self.rolling), self.key, self.spring, self.roll,
                                                  *out], device=self.device)
        for mine, new in zip((self.key, self.spring, self.roll), out):  # recorded launches keep these arrays
            wp.copy(mine, new)

    def overflowed(self) -> int:
        """Contacts that found no free entry since the last reset (each step counts each again)."""
        return int(self.full.numpy()[0])

    def open_contacts(self, ids: np.ndarray | None = None) -> dict:
        """Host copy, for tests and diagnostics: {(particle slot, key): (spring, roll)}."""
        key = self.key.numpy()
        spring = self.spring.numpy()
        roll = self.roll.numpy() if self.rolling else None
        out = {}
        for k, i in zip(*np.nonzero(key != FREE)):
            out[(int(i), int(key[k, i]))] = (spring[k, i], None if roll is None else roll[k, i])
        return out
