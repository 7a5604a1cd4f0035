"""Whether the step kernel calls its collider code out of line.

Only a particle inside a collider's box and bounding sphere runs the collider contacts and the
kinematic hard stop. Inlined, that code costs every thread of the fused kernel registers
(occupancy, spills), used or not; called out of line (CUDA ``__noinline__``), it costs the call's
saving and restoring of the caller's registers, and its mere presence costs the kernel's register
allocation around it. Inlined is the faster in every scene measured on CUDA, a tool touching few
grains of a large bed (bed_rate's stirrer) as well as a wheel on a bed between collider walls, so
AUTO inlines. ``colliders_out_of_line=True`` asks for the other placement; a saved world keeps
the placement of the world that saved it (on CUDA the two may round their multiply-adds
differently, and a loaded world promises to continue bit for bit). On the CPU the choice changes
no bit.
"""

import functools

import warp as wp

from .kernel_args import arg_structs, scalar_type

AUTO = "auto"


@functools.lru_cache(maxsize=None)
def make_near_collider(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    ColliderArgs = arg_structs(precision).colliders

    @wp.func
    def near_collider(xi: vec3, ri: scalar, col: ColliderArgs, c: int):
        """Particle (xi, ri) inside collider c's box and bounding sphere: worth a closer look."""
        rel = xi - col.x[c]
        ext = col.extent[c]
        near = (wp.abs(rel[0]) < ext[0] + ri and wp.abs(rel[1]) < ext[1] + ri
                and wp.abs(rel[2]) < ext[2] + ri)
        return near and wp.length(rel) < col.bound[c] + ri

    return near_collider


def resolve(setting) -> bool:
    """LaunchSettings.colliders_out_of_line: AUTO inlines (see the module docstring); a bool is
    kept."""
    return False if setting == AUTO else bool(setting)
