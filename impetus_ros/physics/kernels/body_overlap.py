"""What each rigid body's sphere overlaps most deeply, and by how much: a plane, a collider, or
another particle (a grain or another body's sphere). Run once at load, and only when a body
starts released (the World's warning names what it overlaps); never part of a step.

Overlaps are measured as the step measures them (the same collider distance), so the warning
names what the step will push the body out of.
"""

import functools

import warp as wp

from ..kernel_args import arg_structs, scalar_type
from .shapes import make_collider_distance

NOTHING = wp.constant(-1)  # what[s] when sphere s overlaps nothing


@functools.lru_cache(maxsize=None)
def make_overlap_kernel(precision: str, kinds: tuple):
    """deepest_overlap over the body spheres: depth[s] and what[s] (a plane's index p; then
    num_planes + a collider's index; then num_planes + col.count + a particle's index)."""
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    vec4 = wp.types.vector(4, scalar)
    zero = scalar(0.0)
    ColliderArgs = arg_structs(precision).colliders
    collider_distance = make_collider_distance(precision, kinds)
    COLLIDERS = len(kinds) > 0

    @wp.kernel(module="unique")
    def deepest_overlap(x: wp.array(dtype=vec3), radius: wp.array(dtype=scalar), first: int,
                        sphere_body: wp.array(dtype=wp.int32), planes: wp.array(dtype=vec4),
                        num_planes: int, col: ColliderArgs, grid: wp.uint64, reach: float,
                        depth: wp.array(dtype=scalar), what: wp.array(dtype=wp.int32)):
        s = wp.tid()
        i = first + s
        xi = x[i]
        ri = radius[i]
        best = zero
        code = NOTHING
        for p in range(num_planes):
            pl = planes[p]
            delta = ri - (wp.dot(vec3(pl[0], pl[1], pl[2]), xi) + pl[3])
            if delta > best:
                best = delta
                code = p
        if wp.static(COLLIDERS):
            for c in range(col.count):
                rel = xi - col.x[c]
                if wp.length(rel) < col.bound[c] + ri:
                    qc = col.q[c]
                    d, nl = collider_distance(col.kind[c], wp.quat_rotate_inv(qc, rel), col.size[c],
                                              col.mesh[c], col.closed[c], col.bound[c] * scalar(2.0) + ri,
                                              scalar(1.0e-3) * ri)
                    if ri - d > best:
                        best = ri - d
                        code = num_planes + c
        # candidates from a float32 grid of every particle; their overlaps in the world's precision
        body = sphere_body[s]
        query = wp.hash_grid_query(grid, wp.vec3(float(xi[0]), float(xi[1]), float(xi[2])), reach)
        for j in query:
            own = j >= first
            if own:
                own = sphere_body[j - first] == body  # a body's spheres never touch each other
            if j != i and not own:
                delta = ri + radius[j] - wp.length(xi - x[j])
                if delta > best:
                    best = delta
                    code = num_planes + col.count + j
        depth[s] = best
        what[s] = code

    return deepest_overlap
