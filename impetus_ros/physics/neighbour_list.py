"""A neighbour list with a skin (Verlet list), refreshed on the device only when needed.

Each particle lists the particles within r_i + r_j + skin of it when the list is built. While no
particle has moved more than half the skin since then, no two have closed in by more than the
skin, so every pair in contact is in the list: the step walks the list (a few candidates) instead
of the 27 cells around it. Every substep:

1. ``flag_moved``: a particle more than half the skin from where the list saw it raises the
   source buffer's ``stale`` flag;
2. ``refresh_neighbours``: if the flag is up, every particle rebuilds its list from the grid (which
   is current: it is built every substep) and records its position; the flag of the buffer the
   step writes is lowered for the next substep's check.

Nothing is read back on the host, so a recorded graph of many steps refreshes by itself. A particle
with more than ``capacity`` candidates (a dense overlap, a big sphere among small ones) is marked
and walks the grid in the step instead: no contact is ever left out.
"""

import functools

import warp as wp

from .kernel_args import arg_structs, fill, scalar_type

CAPACITY = 32  # list entries a particle; more candidates: it walks the grid that step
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

    @wp.kernel(module="unique")
    def flag_moved(x: wp.array(dtype=vec3), x_built: wp.array(dtype=vec3), half_skin: scalar,
                   stale: wp.array(dtype=wp.int32)):
        i = wp.tid()
        if wp.length(x[i] - x_built[i]) > half_skin:
            stale[0] = 1  # every writer writes the same: no race matters

    @wp.kernel(module="unique")
    def refresh_neighbours(grid: wp.uint64, x: wp.array(dtype=vec3), radius: wp.array(dtype=scalar),
                           r_max: scalar, skin: scalar, stale: wp.array(dtype=wp.int32),
                           stale_next: wp.array(dtype=wp.int32), bod: BodyArgs,
                           capacity: int, x_built: wp.array(dtype=vec3),
                           count: wp.array(dtype=wp.int32), items: wp.array(dtype=wp.int32),
                           builds: wp.array(dtype=wp.int32)):
        tid = wp.tid()
        if tid == 0:
            stale_next[0] = 0
            if stale[0] != 0:
                builds[0] = builds[0] + 1
        if stale[0] == 0:
            return
        i = wp.hash_grid_point_id(grid, tid)  # cell order: coherent reads
        xi = x[i]
        ri = radius[i]
        x_built[i] = xi
        bi = int(-1)
        if wp.static(BODIES):
            if i >= bod.first_sphere:
                bi = bod.sphere_body[i - bod.first_sphere]
        n = int(0)
        for j in wp.hash_grid_query(grid, xi, (ri + r_max + skin) * scalar(1.0001)):
            if j != i:
                same = False
                if wp.static(BODIES):
                    if bi >= 0 and j >= bod.first_sphere:
                        same = bod.sphere_body[j - bod.first_sphere] == bi
                reach = (ri + radius[j] + skin) * scalar(1.0 + REACH_SLACK)
                d = xi - x[j]
                if not same and wp.dot(d, d) < reach * reach:
                    if n < capacity:
                        items[i * capacity + n] = j
                    n += 1
        count[i] = n  # > capacity: the step walks the grid for i

    return flag_moved, refresh_neighbours


class NeighbourList:
    name = "neighbour_list"

    def __init__(self, count: int, skin: float, precision: str, device, bodies: bool,
                 capacity: int = CAPACITY):
        self.skin = float(skin)
        self.bodies = bool(bodies)  # a body's spheres are not each other's neighbours
        self.capacity = int(capacity)
        self.precision = precision
        self.device = device
        scalar = scalar_type(precision)
        vec3 = wp.types.vector(3, scalar)
        self._skin = scalar(self.skin)
        self._half_skin = scalar(0.5 * self.skin)
        self.x_built = wp.zeros(count, dtype=vec3, device=device)
        self.count = wp.zeros(count, dtype=wp.int32, device=device)
        self.items = wp.zeros(count * self.capacity, dtype=wp.int32, device=device)
        self.builds = wp.zeros(1, dtype=wp.int32, device=device)
        self._launches = {}  # recorded launches per (positions, flag, next flag) arrays

    def refresh(self, grid_id, x: wp.array, radius: wp.array, r_max: float, stale: wp.array,
                stale_next: wp.array, body_args, cache: bool = True):
        """Flag and, where flagged, rebuild (see the module docstring). ``stale``: the flag of the
        buffer ``x`` is in; ``stale_next``: that of the buffer the step writes. ``cache``: keep the
        recorded launches (for the world's own buffers, not a one-off one)."""
        key = (id(x), id(stale), id(stale_next))
        cmds = self._launches.get(key) if cache else None
        if cmds is None:  # recorded once per buffer pair: replaying skips packing the arguments
            flag_moved, refresh = make_list_kernels(self.precision, self.bodies)
            n = len(x)
            cmds = (wp.launch(flag_moved, dim=n, inputs=[x, self.x_built, self._half_skin, stale],
                              device=self.device, record_cmd=True),
                    wp.launch(refresh, dim=n, inputs=[
                        grid_id, x, radius, scalar_type(self.precision)(r_max), self._skin, stale,
                        stale_next, body_args, self.capacity, self.x_built, self.count, self.items,
                        self.builds], device=self.device, record_cmd=True))
            if cache:
                self._launches[key] = cmds
        for cmd in cmds:
            cmd.launch()

    def kernel_args(self, struct_type):
        return fill(struct_type, count=self.count, items=self.items, capacity=self.capacity)

    def rebuilds(self) -> int:
        """Times the list was rebuilt since the world was made or reset."""
        return int(self.builds.numpy()[0])
