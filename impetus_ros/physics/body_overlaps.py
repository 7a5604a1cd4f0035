"""Which rigid bodies start overlapping something, said at load: a body placed into the floor or
inside a collider is pushed out at no more than world.max_separation_speed, which a user who
meant it to rest there should hear about (one line a body, naming what it overlaps and how deep).
"""
from __future__ import annotations

import numpy as np
import warp as wp

from .kernels.body_overlap import make_overlap_kernel
from .kernels.flags import RELEASE_BIT
from .kernel_args import arg_structs

# Lines beyond this many bodies are summed up in one
MAX_LINES = 5
# Hash grid cells a side (hashed: any extent)
GRID_DIM = 64


def deepest_overlaps(model, state) -> tuple[np.ndarray, np.ndarray]:
    """(depth (S,), what (S,)) of each body sphere: see kernels/body_overlap.py."""
    bodies, dev = model.bodies, model.device
    grid = wp.HashGrid(GRID_DIM, GRID_DIM, GRID_DIM, device=dev)
    points = wp.array(state.x.numpy().astype(np.float32), dtype=wp.vec3, device=dev)
    reach = 2.0 * model.r_max
    grid.build(points, reach)
    depth = wp.zeros(bodies.sphere_count, dtype=model.scalar, device=dev)
    what = wp.zeros(bodies.sphere_count, dtype=wp.int32, device=dev)
    kernel = make_overlap_kernel(model.precision, model.colliders.kinds)
    wp.launch(kernel, dim=bodies.sphere_count, device=dev, inputs=[
        state.x, model.constants.radius, model.count, bodies.sphere_body_d, model.planes,
        model.num_planes, model.colliders.kernel_args(arg_structs(model.precision).colliders),
        grid.id, reach, depth, what])
    return depth.numpy().astype(np.float64), what.numpy()


def describe(model, code: int) -> str:
    """What an overlap code (kernels/body_overlap.py) names."""
    planes, colliders = model.num_planes, model.colliders
    if code < planes:
        return f"plane {code}"
    if code < planes + colliders.count:
        return colliders.label(code - planes)
    j = code - planes - colliders.count
    if j < model.count:
        return f"particle {j}"
    return f"body {model.bodies.sphere_body[j - model.count]}"


def overlap_warnings(model, state, v_cap: float) -> list[str]:
    """One line for each body being released from an initial overlap (after the Stepper's dry
    run has marked the released spheres in ``state.ncontact``); none for a scene without any."""
    bodies = model.bodies
    if bodies is None:
        return []
    released = (state.ncontact.numpy()[model.count:model.n_all] & int(RELEASE_BIT)) != 0
    if not released.any():
        return []  # the common case: no kernel to build
    depth, what = deepest_overlaps(model, state)
    lines = []
    for b in np.unique(bodies.sphere_body[released]):
        mine = np.flatnonzero(bodies.sphere_body == b)
        s = mine[np.argmax(depth[mine])]
        if depth[s] <= 0.0:
            continue  # held only by a neighbour's release
        lines.append(f"body {b} ({bodies.shapes[b].kind}) starts overlapping "
                     f"{describe(model, int(what[s]))} by {depth[s]:.3g} m: it is pushed out at "
                     f"no more than max_separation_speed ({v_cap:g} m/s)")
    if len(lines) > MAX_LINES:
        lines = lines[:MAX_LINES] + [f"... and {len(lines) - MAX_LINES} more bodies start overlapping "
                                     f"something: each is pushed out at no more than "
                                     f"max_separation_speed ({v_cap:g} m/s)"]
    return lines
