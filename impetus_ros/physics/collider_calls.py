"""Whether the step kernel calls its collider code out of line, chosen for the scene it serves.

Only a particle inside a collider's box and bounding sphere runs the collider contacts and the
kinematic hard stop. Inlined, that code costs every thread of the fused kernel registers
(occupancy, spills), used or not, and the more so the more shapes' distance code it holds; called
out of line (CUDA ``__noinline__``), it costs each call the saving and restoring of the caller's
registers, and the kernel its register allocation around the call. Walls and a floor made of
colliders touch a whole layer of grains every step: inline. A tool over a large bed (a plate or a
blade over a bed between planes) touches few grains: out of line, unless every collider is a
sphere (a stirring ball), whose contact code is small enough that inlining it costs less than the
call. So: out of line while under OUT_OF_LINE_BELOW of the particles start near a collider and
some collider is not a sphere, counted when the world is built (where the scene puts the particles
and the colliders); a saved world keeps the choice of the world that saved it. On the CPU the
choice changes no bit; on CUDA the compiler may round the two codes' multiply-adds differently.
"""

import functools

import numpy as np
import warp as wp

from .kernel_args import arg_structs, scalar_type

AUTO = "auto"
# AUTO: out of line below this fraction of the particles near a collider when the world is
# built (where some collider is not a sphere).
OUT_OF_LINE_BELOW = 0.02
# The collider kind whose contact code alone is cheaper inlined, near a collider or not.
SMALL_KIND = "sphere"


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


@functools.lru_cache(maxsize=None)
def make_count_kernel(precision: str):
    scalar = scalar_type(precision)
    vec3 = wp.types.vector(3, scalar)
    ColliderArgs = arg_structs(precision).colliders
    near_collider = make_near_collider(precision)

    @wp.kernel(module="unique")
    def count_near(x: wp.array(dtype=vec3), radius: wp.array(dtype=scalar), col: ColliderArgs,
                   near: wp.array(dtype=wp.int32)):
        i = wp.tid()
        for c in range(col.count):
            if near_collider(x[i], radius[i], col, c):
                wp.atomic_add(near, 0, 1)
                break

    return count_near


def near_fraction(x: wp.array, radius: wp.array, colliders, precision: str) -> float:
    """The fraction of the particles (positions ``x``) inside some collider's box and bounding
    sphere, as the step kernel tests it (the colliders as last uploaded: the world's reset uploads
    them before its first step kernel)."""
    n = len(x)
    if n == 0 or not colliders.count:
        return 0.0
    near = wp.zeros(1, dtype=wp.int32, device=x.device)
    wp.launch(make_count_kernel(precision), dim=n, device=x.device,
              inputs=[x, radius, colliders.kernel_args(arg_structs(precision).colliders), near])
    return float(near.numpy()[0]) / n


def checked(setting):
    """A LaunchSettings.colliders_out_of_line value as given: True, False or AUTO (ValueError
    otherwise: a string such as "false" must not read as True)."""
    if isinstance(setting, (bool, np.bool_)) or (isinstance(setting, str) and setting == AUTO):
        return setting
    raise ValueError(f"colliders_out_of_line: True, False or {AUTO!r}, got {setting!r}")


def resolve(setting, fraction, kinds) -> bool:
    """LaunchSettings.colliders_out_of_line: AUTO picks by the collider ``kinds`` present and the
    fraction of the particles near a collider (``fraction()``, asked only where it decides; see
    the module docstring); a bool is kept."""
    if checked(setting) != AUTO:
        return bool(setting)
    if all(kind == SMALL_KIND for kind in kinds):
        return False
    return bool(fraction() < OUT_OF_LINE_BELOW)
