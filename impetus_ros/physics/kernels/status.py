"""A step call's outcome in one small array, so the host reads it with one copy (one
synchronisation a call)."""

import functools

import warp as wp

from ..kernel_args import WRENCH_LANES, scalar_type

INT_MAX = 2147483647
# bad[2] says what went wrong first: a runaway speed, or non-finite state
FAULT_RUNAWAY = wp.constant(1)
FAULT_NON_FINITE = wp.constant(2)


STATUS_FIELDS = 6  # then each collider's wrench sums: impulse, then moment (x y z each)


@functools.lru_cache(maxsize=None)
def make_status_kernel(precision: str):
    """The first fault (step, particle, kind), the fastest travel of a substep, the particles a
    slots grid dropped, the neighbour list's rebuilds so far; then each of ``colliders``' wrench
    sums, its lanes added up (a wrench read then needs no copy of its own). Launched with a
    thread per collider (at least one): thread 0 also writes the first fields."""
    scalar = scalar_type(precision)

    @wp.kernel(module="unique")
    def gather_status(bad: wp.array(dtype=wp.int32), travel: wp.array(dtype=scalar),
                      dropped: wp.array(dtype=wp.int32), builds: wp.array(dtype=wp.int32),
                      colliders: int, impulse: wp.array2d(dtype=wp.vec3d), moment: wp.array2d(dtype=wp.vec3d),
                      out: wp.array(dtype=wp.float64)):
        c = wp.tid()
        if c == 0:
            out[0] = wp.float64(bad[0])
            out[1] = wp.float64(bad[1])
            out[2] = wp.float64(bad[2])
            out[3] = wp.float64(travel[0])
            out[4] = wp.float64(dropped[0])
            out[5] = wp.float64(builds[0])
        if c < colliders:
            p = wp.vec3d()
            m = wp.vec3d()
            # unrolled: every lane's load goes out before the sums wait on the first (a loop
            # waited on each in turn); summed in lane order all the same
            for lane in range(wp.static(WRENCH_LANES)):
                p = p + impulse[c, lane]
                m = m + moment[c, lane]
            for k in range(3):
                out[STATUS_FIELDS + 6 * c + k] = p[k]
                out[STATUS_FIELDS + 6 * c + 3 + k] = m[k]

    return gather_status
