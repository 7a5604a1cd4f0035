"""A neighbour list with a skin (Verlet list), refreshed on the device only when needed.

Each particle lists the particles within r_i + r_j + skin of it when the list is built. While no
particle has moved more than half the skin since then, no two have closed in by more than the
skin, so every pair in contact is in the list: the step walks the list (a few candidates) instead
of the 27 cells around it. Every substep:

1. only if the source buffer's ``stale`` flag is up: the bucket grid is rebuilt from the current
   positions (buckets.py), every particle rebuilds its list from it and records its position,
   and both buffers' flags are lowered;
2. the step kernel raises the flag of the buffer it writes for any particle it moves more than
   half the skin from where the list saw it (``flag_spheres`` does so for bodies' spheres, which
   the body pass places after the step).

Step 1 is a conditional node in a recorded CUDA graph (skipped whole while the list holds) and
kernels that return at once elsewhere; nothing is read back on the host, so a recorded graph of
many steps refreshes by itself. The list is kept entry by entry ([entry, particle], like the
histories), so neighbouring threads read their n-th entries from one line. Each particle's entries
are sorted by slot, so the step sums its contacts in the same order on every run whatever order
the grid's atomics left. A particle with more than
``capacity`` candidates (a dense overlap, a big sphere among small ones) is marked and walks the
bucket grid in the step instead: no contact is ever left out. That grid is as old as the list,
which is enough: every particle is within half a skin of where the grid saw it, so a partner in
contact is still within one cell (2 r_max + skin) of it.
"""

import functools
import logging
import math

import warp as wp

from ..kernel_args import arg_structs, fill, scalar_type
from .buckets import EMPTY, BucketGrid, make_bucket_funcs, table_bits_for

log = logging.getLogger("impetus_ros.physics")

# List entries a particle; a particle with more candidates walks the grid that step instead.
# Among equal spheres at most 12 touch one and, within the skin of a random pile, 11-12 are
# candidates (the densest packing's next shell is at 2.83 r): 16. A larger sphere among smaller
# ones has more, about as its surface grows: CAPACITY_EQUAL ((1 + r_max/r_min) / 2)^2, to MAX.
CAPACITY_EQUAL, CAPACITY_MAX = 16, 32
SKIN_FRACTION = 0.2  # skin, in radii of the smallest particle
# A pair joins the list slightly inside the skin's edge as well, so round-off in the distances
# (float32) cannot leave out a pair the half-skin test lets close in by exactly the skin.
REACH_SLACK = 1.0e-4


@functools.lru_cache(maxsize=None)
def make_list_kernels(precision: str, bodies: bool):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    BodyArgs = arg_structs(precision).bodies
    BODIES = bodies
    cell_of, _, bucket_around = make_bucket_funcs(precision)

    @wp.kernel(module="unique")
    def flag_spheres(x: wp.array(dtype=vec3), x_built: wp.array(dtype=vec3), first: int,
                     half_skin: scalar, stale: wp.array(dtype=wp.int32)):
        i = first + wp.tid()
        if wp.length(x[i] - x_built[i]) > half_skin:
            stale[0] = 1  # every writer writes the same: no race matters

    @wp.kernel(module="unique")
    def lower_flags(stale: wp.array(dtype=wp.int32), stale_next: wp.array(dtype=wp.int32)):
        # after the rebuild's last read of stale: the list now holds for both buffers
        stale[0] = 0
        stale_next[0] = 0

    @wp.kernel(module="unique")
    def refresh_neighbours(stale: wp.array(dtype=wp.int32), x: wp.array(dtype=vec3),
                           radius: wp.array(dtype=scalar), skin: scalar, head: wp.array(dtype=wp.int32),
                           next_of: wp.array(dtype=wp.int32), inv_cell: scalar,
                           dims: wp.array(dtype=wp.vec3i),
                           bod: BodyArgs, capacity: int, x_built: wp.array(dtype=vec3),
                           count: wp.array(dtype=wp.int32), items: wp.array2d(dtype=wp.int32),
                           builds: wp.array(dtype=wp.int32)):
        if stale[0] == 0:
            return
        i = wp.tid()  # slot i: the state is kept in cell order, so neighbouring threads read nearby
        if i == 0:
            builds[0] = builds[0] + 1
        xi = x[i]
        ri = radius[i]
        x_built[i] = xi
        bi = int(-1)
        if wp.static(BODIES):
            if i >= bod.first_sphere:
                bi = bod.sphere_body[i - bod.first_sphere]
        c = cell_of(xi, inv_cell)
        mask = dims[0]
        n = int(0)
        for k in range(27):  # a flat loop: 27 copies of the body would be unrolled otherwise
            j = head[bucket_around(c, k, mask)]
            while j != EMPTY:
                if j != i:
                    same = False
                    if wp.static(BODIES):
                        if bi >= 0 and j >= bod.first_sphere:
                            same = bod.sphere_body[j - bod.first_sphere] == bi
                    reach = (ri + radius[j] + skin) * scalar(1.0 + REACH_SLACK)
                    d = xi - x[j]
                    if not same and wp.dot(d, d) < reach * reach:
                        if n < capacity:
                            items[n, i] = j
                        n += 1
                j = next_of[j]
        count[i] = n  # > capacity: the step walks the grid for i
        # insertion sort by slot: the same list whatever order the buckets were filled in
        for a in range(1, wp.min(n, capacity)):
            v = items[a, i]
            b = a - 1
            while b >= 0 and items[b, i] > v:
                items[b + 1, i] = items[b, i]
                b -= 1
            items[b + 1, i] = v

    @wp.kernel(module="unique")
    def permute_rows(order: wp.array(dtype=wp.int32), new_of_old: wp.array(dtype=wp.int32), count: int,
                     capacity: int, listed: wp.array(dtype=wp.int32), items: wp.array2d(dtype=wp.int32),
                     x_built: wp.array(dtype=vec3), listed_out: wp.array(dtype=wp.int32),
                     items_out: wp.array2d(dtype=wp.int32), x_built_out: wp.array(dtype=vec3)):
        s = wp.tid()  # the new slot; bodies' spheres (>= count) keep theirs
        o = s
        if s < count:
            o = order[s]
        n = listed[o]
        listed_out[s] = n
        x_built_out[s] = x_built[o]
        if n <= capacity:  # (a row past it is not the particle's: it walks the grid)
            for a in range(n):
                j = items[a, o]
                if j < count:
                    j = new_of_old[j]
                items_out[a, s] = j

    return flag_spheres, lower_flags, refresh_neighbours, permute_rows


def capacity_for(r_min: float, r_max: float) -> int:
    """List entries a particle for radii from r_min to r_max (see CAPACITY_EQUAL)."""
    ratio = r_max / r_min if r_min > 0.0 else math.inf
    if not ratio < 2.0 * math.sqrt(CAPACITY_MAX / CAPACITY_EQUAL) - 1.0:  # past it (or not a number)
        return CAPACITY_MAX
    want = CAPACITY_EQUAL * (0.5 * (1.0 + ratio)) ** 2  # under CAPACITY_MAX here
    return 4 * math.ceil(want / 4.0 - 1e-9)


class NeighbourList:
    name = "neighbour_list"

    def __init__(self, count: int, skin: float, r_max: float, precision: str, device, bodies: bool,
                 capacity: int = CAPACITY_MAX):
        self.skin = float(skin)
        self.bodies = bool(bodies)  # a body's spheres are not each other's neighbours
        self.capacity = int(capacity)
        self.precision = precision
        self.device = device
        self._device = wp.get_device(device)  # asked every substep whether it is capturing
        scalar = scalar_type(precision)
        vec3 = wp.types.vector(3, scalar)
        self._skin = scalar(self.skin)
        self._half_skin = scalar(0.5 * self.skin)
        # A cell holds the longest reach of the list (r_i + r_j + skin, with the slack) and of the
        # overflow walk (r_i + r_j + half a skin from where the grid saw the partner).
        cell = (2.0 * r_max + self.skin) * (1.0 + 4.0 * REACH_SLACK)
        self.grid = BucketGrid(count, cell, table_bits_for(count), precision, device)
        self.x_built = wp.zeros(count, dtype=vec3, device=device)
        self.count = wp.zeros(count, dtype=wp.int32, device=device)
        # 2-D: more than 2^31 entries in all stay addressable; entry-major (module docstring)
        self.items = wp.zeros((self.capacity, count), dtype=wp.int32, device=device)
        self.builds = wp.zeros(1, dtype=wp.int32, device=device)
        # Conditional graph nodes for the rebuild (CUDA); off once a graph holding one failed to
        # instantiate (the rebuild kernels then return at once when nothing moved enough).
        self.conditional = self._device.is_cuda
        self._launches = {}  # recorded launches per (positions, flag, next flag) arrays
        self._carry = None  # see carry_with

    def carry_with(self, carry):
        """Keep the contacts' histories at their partners' entries: ``carry(stale)`` is the
        recorded launch that moves them to a rebuilt list's entries and takes that list (it is
        written aside for it, into ``fresh_count`` and ``fresh_items``)."""
        self.fresh_count = wp.zeros_like(self.count)
        self.fresh_items = wp.zeros_like(self.items)
        self._carry = carry
        self._launches.clear()

    def permute(self, order: wp.array, new_of_old: wp.array, count: int):
        """The loose particles moved (cell_order.py): each list, and where it was built, to its
        particle's new slot, its entries renamed, so a list's entries still name the partners its
        histories belong to (and a saved world's list, rebuilt where it was built, is this one)."""
        permute_rows = make_list_kernels(self.precision, self.bodies)[3]
        mine = (self.count, self.items, self.x_built)
        out = [wp.zeros_like(a) for a in mine]
        wp.launch(permute_rows, dim=len(self.count), inputs=[order, new_of_old, count, self.capacity,
                                                            *mine, *out], device=self.device)
        for a, new in zip(mine, out):  # recorded launches keep these arrays
            wp.copy(a, new)

    def refresh(self, x: wp.array, radius: wp.array, stale: wp.array, stale_next: wp.array,
                body_args, cache: bool = True):
        """Rebuild where flagged (see the module docstring). ``stale``: the flag of the buffer ``x``
        is in; ``stale_next``: that of the buffer the step writes. ``cache``: keep the recorded
        launches (for the world's own buffers, not a one-off one)."""
        key = (id(x), id(stale), id(stale_next))
        rebuild = self._launches.get(key) if cache else None
        if rebuild is None:  # recorded once per buffer pair: replaying skips packing the arguments
            _, lower, refresh, _ = make_list_kernels(self.precision, self.bodies)
            g = self.grid
            # with histories to carry, the new list is written aside and the carry takes it
            count, items = (self.count, self.items) if self._carry is None else (self.fresh_count, self.fresh_items)
            rebuild = g.launches(x, stale) + [
                wp.launch(refresh, dim=len(x), inputs=[
                    stale, x, radius, self._skin, g.head, g.next_of, g.inv_cell, g.dims, body_args,
                    self.capacity, self.x_built, count, items, self.builds],
                    device=self.device, record_cmd=True)]
            if self._carry is not None:
                rebuild.append(self._carry(stale))
            rebuild.append(wp.launch(lower, dim=1, inputs=[stale, stale_next], device=self.device,
                                     record_cmd=True))
            if cache:
                self._launches[key] = rebuild
        if self.conditional and self._device.is_capturing:
            wp.capture_if(stale, on_true=lambda: [cmd.launch() for cmd in rebuild])
        else:
            for cmd in rebuild:
                cmd.launch()

    def rebuild_as_built(self, radius: wp.array, body_args):
        """The list and its grid again from ``x_built`` (a saved world keeps only where the list
        was built): the same list, and the rebuild count as it was."""
        builds = self.builds.numpy().copy()
        flag = wp.ones(1, dtype=wp.int32, device=self.device)
        spare = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.refresh(wp.clone(self.x_built), radius, flag, spare, body_args, cache=False)
        self.builds.assign(builds)

    def flag_spheres(self, x: wp.array, first: int, stale: wp.array):
        """Raise ``stale`` if a body's sphere (slots ``first`` on, as placed in ``x``) moved half the skin."""
        if len(x) > first:
            flag = make_list_kernels(self.precision, self.bodies)[0]
            wp.launch(flag, dim=len(x) - first, inputs=[x, self.x_built, int(first), self._half_skin,
                                                        stale], device=self.device)

    def no_conditional(self, why: str):
        """A graph with the conditional rebuild failed to instantiate: record plain ones from now."""
        if self.conditional:
            log.warning("neighbour list: conditional graph nodes unavailable (%s); the rebuild "
                        "kernels run every substep and return at once when nothing moved", why)
        self.conditional = False

    def kernel_args(self, struct_type):
        g = self.grid
        return fill(struct_type, count=self.count, items=self.items, capacity=self.capacity,
                    head=g.head, next_of=g.next_of, inv_cell=g.inv_cell, mask=g.dims,
                    x_built=self.x_built, half_skin=self._half_skin)

    def fit(self, x: wp.array, count: int):
        """Fit the grid's table to where the first ``count`` of ``x`` are; the list must then be
        rebuilt before it is walked (the caller raises the flag)."""
        self.grid.fit(x, count)

    def rebuilds(self) -> int:
        """Times the list was rebuilt since the world was made or reset."""
        return int(self.builds.numpy()[0])
